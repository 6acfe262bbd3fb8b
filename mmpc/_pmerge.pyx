# Merging of marker particles (docs/method.md, "Particles as boxes"; the paper's §7), cell by
# cell. A particle stands for an axis-aligned box (centre x, y; widths wx, wy); a merge keeps
# mass, energy and volume, and the merged box has the union's area-weighted first and second
# moments (its centre and widths), so a merge moves no material's centroid.

from libc.math cimport fabs, sqrt

from mmpc._particles cimport ParticleArrays, ParticleWork, bucket_cells
from mmpc._slabs cimport MAXR, _repartition, _same_state

# pieces of one particle merge when together they are a box: the box of their moments has
# their area to this relative tolerance (round-off of the cuts is ~1e-15; a piece that moved
# apart by a step's shear differs by ~dt |grad u| ~ 1e-3)
cdef double BOX_TOL = 1e-12


cdef struct Mom:
    double A, sx, sy, sxx, syy, x0, y0, V, vx, vy


cdef struct Box:
    double cx, cy, wx, wy


cdef inline void _mom_start(Mom* M, double x0, double y0) noexcept nogil:
    M.A = 0.0; M.sx = 0.0; M.sy = 0.0; M.sxx = 0.0; M.syy = 0.0
    M.x0 = x0; M.y0 = y0
    M.V = 0.0; M.vx = 0.0; M.vy = 0.0


cdef inline void _area_add(Mom* M, double x, double y, double wx, double wy) noexcept nogil:
    """A box's area moments into M (what the box's widths need: _box_area)."""
    cdef double a = wx * wy, u = x - M.x0, v = y - M.y0
    M.A += a
    M.sx += a * u
    M.sy += a * v
    M.sxx += a * (u * u + wx * wx / 12.0)
    M.syy += a * (v * v + wy * wy / 12.0)


cdef inline void _mom_add(Mom* M, double x, double y, double wx, double wy,
                          double vol) noexcept nogil:
    cdef double a = wx * wy, u = x - M.x0, v = y - M.y0
    M.V += vol
    M.vx += vol * u
    M.vy += vol * v
    M.A += a
    M.sx += a * u
    M.sy += a * v
    M.sxx += a * (u * u + wx * wx / 12.0)
    M.syy += a * (v * v + wy * wy / 12.0)


cdef inline void _spreads(Mom* M, double* vx, double* vy) noexcept nogil:
    """The area-weighted variances of the moments along x and y (about the area's centroid)."""
    cdef double u = M.sx / M.A, v = M.sy / M.A
    vx[0] = M.sxx / M.A - u * u
    vy[0] = M.syy / M.A - v * v


cdef inline double _width(double var) noexcept nogil:
    """A box's width from its variance along that axis (w^2 / 12)."""
    return sqrt(12.0 * var) if var > 0.0 else 0.0


cdef inline Box _mom_box(Mom* M) noexcept nogil:
    """The box of the moments: centred at the volume-weighted centroid (Σ V x is kept, also
    where a box's area is not its volume: a width held to the cell's), with the area-weighted
    second moments about the area's centroid."""
    cdef double vx = 0.0, vy = 0.0  # (set by _spreads)
    cdef Box B
    _spreads(M, &vx, &vy)
    if M.V > 0.0:
        B.cx = M.x0 + M.vx / M.V
        B.cy = M.y0 + M.vy / M.V
    else:
        B.cx = M.x0 + M.sx / M.A
        B.cy = M.y0 + M.sy / M.A
    B.wx = _width(vx)
    B.wy = _width(vy)
    return B


cdef inline double _box_area(Mom* M) noexcept nogil:
    """The area of the moments' box (its widths as _mom_box makes them, without its centre:
    the merge's choices need only this)."""
    cdef double vx = 0.0, vy = 0.0  # (set by _spreads)
    _spreads(M, &vx, &vy)
    return _width(vx) * _width(vy)


cdef inline bint _is_box(Mom* M) noexcept nogil:
    """Whether the moments' box has the pieces' area to BOX_TOL (relative), most refusals
    decided without the square roots: where its squared area, 144 vx vy, is off the pieces'
    squared area by more than 4 BOX_TOL of it, the excess is at least 2 BOX_TOL (less rounding,
    ~1e-15). No area, or a width 0 (the box has no area: the excess is 1): not a box."""
    cdef double vx = 0.0, vy = 0.0, a2  # (vx, vy set by _spreads)
    if M.A <= 0.0:
        return False
    _spreads(M, &vx, &vy)
    if not (vx > 0.0 and vy > 0.0):
        return False
    a2 = M.A * M.A
    if fabs((12.0 * vx) * (12.0 * vy) - a2) > 4.0 * BOX_TOL * a2:
        return False
    return fabs(_width(vx) * _width(vy) - M.A) / M.A <= BOX_TOL


cdef inline void _absorb(Py_ssize_t p, Py_ssize_t q, double[::1] vol, double[::1] rho,
                         double[::1] e, double[:, ::1] ph, int[::1] hmax) noexcept nogil:
    """q's mass, energy, volume and history into p (p's geometry is set by the caller)."""
    cdef double m1 = rho[p] * vol[p], m2 = rho[q] * vol[q], m = m1 + m2
    cdef Py_ssize_t v
    for v in range(ph.shape[0]):
        if hmax[v]:
            if ph[v, q] > ph[v, p]:
                ph[v, p] = ph[v, q]
        elif m > 0.0:
            ph[v, p] = (ph[v, p] * m1 + ph[v, q] * m2) / m
    e[p] = (e[p] * m1 + e[q] * m2) / m if m > 0.0 else e[p]
    vol[p] = vol[p] + vol[q]
    rho[p] = m / vol[p]
    vol[q] = 0.0


cdef inline double _pair_cost(Mom* Mp, Py_ssize_t p, Py_ssize_t q, double[::1] x,
                              double[::1] y, double[::1] wx, double[::1] wy) noexcept nogil:
    """The area the box of p and q's moments has beyond theirs (what merging them smears);
    Mp: p's area moments alone (_mom_start at p, _area_add of p), the same for every q."""
    cdef Mom M = Mp[0]
    _area_add(&M, x[q], y[q], wx[q], wy[q])
    if M.A <= 0.0:
        return (x[p] - x[q]) ** 2 + (y[p] - y[q]) ** 2
    return _box_area(&M) - M.A


cdef inline void _merge_pair(Py_ssize_t p, Py_ssize_t q, double[::1] x, double[::1] y,
                             double[::1] wx, double[::1] wy, double[::1] vol, double[::1] rho,
                             double[::1] e, long[::1] pid, long[::1] lin, double[:, ::1] ph,
                             int[::1] hmax) noexcept nogil:
    """Merge q into p: the box of their moments; the identity of the heavier (or the mother)."""
    cdef Mom M
    cdef Box B
    _mom_start(&M, x[p], y[p])
    _mom_add(&M, x[p], y[p], wx[p], wy[p], vol[p])
    _mom_add(&M, x[q], y[q], wx[q], wy[q], vol[q])
    if lin[p] == pid[q] or (lin[q] != pid[p] and rho[q] * vol[q] > rho[p] * vol[p]):
        pid[p] = pid[q]
        lin[p] = lin[q]
    if M.A > 0.0:
        B = _mom_box(&M)
        x[p] = B.cx
        y[p] = B.cy
        wx[p] = B.wx
        wy[p] = B.wy
    _absorb(p, q, vol, rho, e, ph, hmax)


cdef inline Py_ssize_t _least_smear(Py_ssize_t p, Py_ssize_t b0, Py_ssize_t b1, int[::1] order,
                                    int[::1] mat, double[::1] x, double[::1] y,
                                    double[::1] wx, double[::1] wy,
                                    double[::1] vol) noexcept nogil:
    """The particle of p's material in the cell (order[b0:b1]) whose union with p smears the
    least (_pair_cost), or -1."""
    cdef Py_ssize_t b, s, q = -1
    cdef double cost, best = 1e300
    cdef Mom Mp
    _mom_start(&Mp, x[p], y[p])
    _area_add(&Mp, x[p], y[p], wx[p], wy[p])
    for b in range(b0, b1):
        s = order[b]
        if s == p or vol[s] <= 0.0 or mat[s] != mat[p]:
            continue
        cost = _pair_cost(&Mp, p, s, x, y, wx, wy)
        if cost < best:
            best = cost
            q = s
    return q


# a box whose area is its volume within this (relative) keeps its shape in step 3
cdef double FULL = 1e-9


cdef inline long _root(Py_ssize_t p, long[::1] lin, long[::1] pid) noexcept nogil:
    """p's lineage: its mother's id (lin), or its own where it has none (lin < 0)."""
    return lin[p] if lin[p] >= 0 else pid[p]


cdef void _link_lineages(int[::1] order, Py_ssize_t b0, Py_ssize_t b1, int[::1] mat,
                         double[::1] vol, long[::1] roots, int[::1] gnext,
                         int[::1] gfirst) noexcept nogil:
    """The live particles of the cell (order[b0:b1]) linked by lineage and material in the
    cell's order: gfirst[p] the first of p's, gnext[p] the next after p (-1: none)."""
    cdef Py_ssize_t a, b, p, q
    for a in range(b0, b1):
        p = order[a]
        if vol[p] <= 0.0:
            continue
        gnext[p] = -1
        gfirst[p] = <int>p
        for b in range(a - 1, b0 - 1, -1):  # the last piece before p
            q = order[b]
            if vol[q] > 0.0 and roots[q] == roots[p] and mat[q] == mat[p]:
                gnext[q] = <int>p
                gfirst[p] = gfirst[q]
                break


cdef Py_ssize_t _join_lineages(int[::1] order, Py_ssize_t b0, Py_ssize_t b1, double[::1] x,
                               double[::1] y, double[::1] wx, double[::1] wy, double[::1] vol,
                               double[::1] rho, double[::1] e, int[::1] mat, long[::1] pid,
                               long[::1] lin, double[:, ::1] ph, int[::1] hmax,
                               long[::1] roots, int[::1] gnext, int[::1] gfirst) noexcept nogil:
    """Merge, step 1: in the cell's particles order[b0:b1], the pieces of one lineage (roots:
    each particle's, _root; a join keeps it) join where together (or two of them) they form a
    box (BOX_TOL). Each lineage's pieces are walked in the cell's order through their links
    (_link_lineages; a piece merged away is passed over), so a particle meets its lineage's
    pieces alone, not the whole cell. Returns the number merged away."""
    cdef Py_ssize_t a, p, q, g, surv, merged = 0
    cdef long root
    cdef int again
    cdef Mom M, Mp
    cdef Box B
    if b1 - b0 <= 1:
        return 0
    _link_lineages(order, b0, b1, mat, vol, roots, gnext, gfirst)
    # 1. pieces of one lineage
    again = 1
    while again:
        again = 0
        for a in range(b0, b1):
            p = order[a]
            if vol[p] <= 0.0:
                continue
            root = roots[p]
            _mom_start(&M, x[p], y[p])
            g = 0
            surv = p
            q = gfirst[p]
            while q >= 0:
                if vol[q] > 0.0:
                    _mom_add(&M, x[q], y[q], wx[q], wy[q], vol[q])
                    g += 1
                    if pid[q] == root:
                        surv = q
                q = gnext[q]
            if g < 2:
                continue
            if _is_box(&M):
                B = _mom_box(&M)
                q = gfirst[p]
                while q >= 0:
                    if q != surv and vol[q] > 0.0:
                        _absorb(surv, q, vol, rho, e, ph, hmax)
                        merged += 1
                    q = gnext[q]
                x[surv] = B.cx
                y[surv] = B.cy
                wx[surv] = B.wx
                wy[surv] = B.wy
                again = 1
                continue
            _mom_start(&Mp, x[p], y[p])  # p's area moments, until p changes
            _area_add(&Mp, x[p], y[p], wx[p], wy[p])
            q = gnext[p]
            while q >= 0:
                if vol[q] > 0.0 and vol[p] > 0.0:
                    M = Mp
                    _area_add(&M, x[q], y[q], wx[q], wy[q])
                    if _is_box(&M):
                        _merge_pair(p, q, x, y, wx, wy, vol, rho, e, pid, lin, ph, hmax)
                        merged += 1
                        again = 1
                        _mom_start(&Mp, x[p], y[p])
                        _area_add(&Mp, x[p], y[p], wx[p], wy[p])
                q = gnext[q]
    return merged


cdef Py_ssize_t _join_states(int[::1] order, Py_ssize_t b0, Py_ssize_t b1, double xlo,
                             double xhi, double ylo, double yhi, bint rz, double[::1] x,
                             double[::1] y, double[::1] wx, double[::1] wy, double[::1] vol,
                             double[::1] rho, double[::1] e, int[::1] mat, double[:, ::1] ph,
                             int[::1] hmax, bint joins) noexcept nogil:
    """Merge, step 1b: each material whose particles in the cell [xlo, xhi] x [ylo, yhi]
    (order[b0:b1]) all hold one state, as the fewest slabs of their union (_repartition);
    not for classical PIC (joins False). Returns the number merged away."""
    cdef Py_ssize_t a, b, p, q, g, merged = 0
    cdef Py_ssize_t idx[MAXR]
    cdef Py_ssize_t s
    cdef unsigned int done = 0  # the materials whose whole group was refused
    # 1b. each material's particles, all of one state: the fewest slabs of their union
    # (_repartition); not for classical PIC (joins False), whose particles are points
    # that move whole. A material's whole group that _repartition refused is not tried
    # again from another of its particles: the refusal depends on the set alone (its
    # boxes' overlaps and bands), not on which particle leads it. (Slabs it made may join
    # again from the next particle: their edges are the clusters' means.)
    for a in range(b0, b1 if joins else b0):
        p = order[a]
        if vol[p] <= 0.0 or (done >> mat[p]) & 1:
            continue
        # p's material's particles, p first, each of p's state (else none)
        idx[0] = p
        g = 1
        for b in range(b0, b1):
            q = order[b]
            if vol[q] <= 0.0 or q == p or mat[q] != mat[p]:
                continue
            if g < MAXR and _same_state(p, q, rho, e, ph):
                idx[g] = q
                g += 1
            else:
                g = MAXR + 1
                break
        if 2 <= g <= MAXR:
            s = _repartition(idx, g, xlo, xhi, ylo, yhi, rz, x, y, wx, wy, vol, rho, e, ph,
                             hmax)
            if s == 0:
                done |= 1u << mat[p]
            merged += s
    return merged


cdef Py_ssize_t _small_and_surplus(int[::1] order, Py_ssize_t b0, Py_ssize_t b1,
                                   double cellvol, double dxc, double dyc, double dist,
                                   double vmin, int nmax, double[::1] x, double[::1] y,
                                   double[::1] wx, double[::1] wy, double[::1] vol,
                                   double[::1] rho, double[::1] e, int[::1] mat,
                                   long[::1] pid, long[::1] lin, double[:, ::1] ph,
                                   int[::1] hmax, int[::1] live) noexcept nogil:
    """Merge, step 2: in the cell (volume cellvol, widths dxc, dyc; order[b0:b1]) a particle
    below vmin of the cell, then (dist > 0) any two closer than dist cell widths both ways,
    then the smallest of a material above nmax merge with the partner that smears the least
    (live: scratch for a material's particles of the cell). Returns the number merged away."""
    cdef Py_ssize_t a, b, p, q, s, t, count, merged = 0
    # 2. small particles, close pairs (dist > 0), then the cap per material
    for a in range(b0, b1):
        p = order[a]
        if vol[p] <= 0.0 or not vol[p] < vmin * cellvol:
            continue
        q = _least_smear(p, b0, b1, order, mat, x, y, wx, wy, vol)
        if q >= 0:
            _merge_pair(q, p, x, y, wx, wy, vol, rho, e, pid, lin, ph, hmax)
            merged += 1
    if dist > 0.0:
        for a in range(b0, b1):
            p = order[a]
            for b in range(a + 1, b1):
                q = order[b]
                if vol[p] > 0.0 and vol[q] > 0.0 and mat[q] == mat[p] and \
                        fabs(x[p] - x[q]) < dist * dxc and \
                        fabs(y[p] - y[q]) < dist * dyc:
                    _merge_pair(p, q, x, y, wx, wy, vol, rho, e, pid, lin, ph, hmax)
                    merged += 1
    for a in range(b0, b1):
        p = order[a]
        if vol[p] <= 0.0:
            continue
        # once per material: at its first particle in the cell
        count = 0
        for b in range(b0, a):
            if vol[order[b]] > 0.0 and mat[order[b]] == mat[p]:
                count = 1
                break
        if count:
            continue
        # its live particles in the cell's order (what the scans below would meet)
        count = 0
        for b in range(a, b1):
            if vol[order[b]] > 0.0 and mat[order[b]] == mat[p]:
                live[count] = order[b]
                count += 1
        while count > nmax:
            # the smallest (the first of least volume) merges with the partner that smears
            # the least (the first of least cost)
            t = 0
            for b in range(1, count):
                if vol[live[b]] < vol[live[t]]:
                    t = b
            s = live[t]
            q = _least_smear(s, 0, count, live, mat, x, y, wx, wy, vol)
            if q < 0:
                break
            _merge_pair(q, s, x, y, wx, wy, vol, rho, e, pid, lin, ph, hmax)
            merged += 1
            count -= 1
            for b in range(t, count):  # s leaves the list, the others keep their order
                live[b] = live[b + 1]
    return merged


cdef void _fit_boxes(int[::1] order, Py_ssize_t b0, Py_ssize_t b1, double dxc, double dyc,
                     bint rz, double[::1] y, double[::1] wx, double[::1] wy,
                     double[::1] vol) noexcept nogil:
    """Merge, step 3: every box of the cell (order[b0:b1]) takes the area of its volume (over
    its radius in r-z) unless it has it to FULL, within the cell's widths dxc, dyc, and in r-z
    off the axis."""
    cdef Py_ssize_t a, p
    cdef double target, area, fit
    # 3. the boxes follow their volumes, inside the cell's widths
    for a in range(b0, b1):
        p = order[a]
        if vol[p] <= 0.0:
            continue
        target = vol[p]
        if rz:
            if y[p] < 0.5 * wy[p] or y[p] <= 0.0:
                y[p] = 0.5 * wy[p] if wy[p] > 0.0 else 0.25 * dyc
            target = vol[p] / y[p]
        area = wx[p] * wy[p]
        if fabs(target - area) <= FULL * area:
            pass
        elif area > 0.0 and target > 0.0:
            fit = sqrt(target / area)
            wx[p] *= fit
            wy[p] *= fit
        elif target > 0.0:
            wx[p] = sqrt(target)
            wy[p] = wx[p]
        if wx[p] > dxc:
            wx[p] = dxc
        if wy[p] > dyc:
            wy[p] = dyc
        if rz and y[p] < 0.5 * wy[p]:
            y[p] = 0.5 * wy[p]


def merge(ParticleArrays P, Py_ssize_t n, ParticleWork W, double[::1] xn, double[::1] yn,
          double[:, ::1] cvol, double dist, double vmin, int nmax,
          int[::1] hmax, bint rz, bint joins=True):
    """Merging (§7) cell by cell, of the particles 0..n-1 of P (W: scratch, the particles
    bucketed by cell key pk * NX + pi; cvol (NY, NX) the cell volumes, xn, yn the nodes).

    1. Pieces of one particle (one lineage: a mother and her daughters) merge when together, or
       two of them, they form a box (BOX_TOL): what a split cut apart is joined again, and a
       merge never smears a piece over where the material is not.
    1b. A material whose particles in a cell all hold one state (SAME) and whose boxes do not
       overlap is re-partitioned into the fewest slabs of their union (_repartition): joins
       across lineages that change neither shape nor state. A material of two or more states
       in the cell keeps its boxes (docs/decisions.md).
    2. A particle smaller than vmin of the cell volume, or the smallest of a material holding
       more than nmax particles in the cell, merges with the particle of its material whose
       union smears the least area (_pair_cost); with dist > 0 also any two closer than dist
       cell widths along both axes.
    3. Every box's area follows its volume (area = volume, or volume / radius in r-z: the
       thermodynamics changes the volume, the strain the box), its widths at most the cell's,
       and in r-z it stays off the axis (y >= wy / 2).

    joins: step 1b (MPM); classical PIC skips it.

    A merged-away particle gets vol = 0 (compacted by the caller). History (P.h, hmax): max or
    mass-weighted. Returns the number merged away."""
    cdef Py_ssize_t NX = cvol.shape[1]
    cdef Py_ssize_t c, nk = cvol.shape[0] * NX, k, i, b0, b1, merged = 0
    cdef double dxc, dyc
    cdef double[::1] x = P.x, y = P.y, wx = P.wx, wy = P.wy, vol = P.vol, rho = P.rho, e = P.e
    cdef int[::1] mat = P.mat
    cdef long[::1] pid = P.pid, lin = P.lin
    cdef double[:, ::1] ph = P.h
    W.reserve(P.cap)
    cdef int[::1] start = W.start, order = W.order, live = W.keys  # (free in the merge)
    cdef long[::1] roots = W.roots
    if W.start.shape[0] != nk + 1:
        raise ValueError("merge: the work's cells are not the grid's")
    with nogil:
        bucket_cells(&P.pk[0], &P.pi[0], n, NX, start, order, W.cursor)
        for c in range(n):  # (step 1 keeps every root; later steps touch only their cell)
            roots[c] = _root(c, lin, pid)
        for c in range(nk):
            b0 = start[c]
            b1 = start[c + 1]
            if b1 == b0:
                continue
            k = c // NX
            i = c - k * NX
            dxc = xn[i + 1] - xn[i]
            dyc = yn[k + 1] - yn[k]
            merged += _join_lineages(order, b0, b1, x, y, wx, wy, vol, rho, e, mat, pid, lin,
                                     ph, hmax, roots, W.gnext, W.gfirst)
            merged += _join_states(order, b0, b1, xn[i], xn[i + 1], yn[k], yn[k + 1], rz, x, y,
                                   wx, wy, vol, rho, e, mat, ph, hmax, joins)
            merged += _small_and_surplus(order, b0, b1, cvol[k, i], dxc, dyc, dist, vmin, nmax,
                                         x, y, wx, wy, vol, rho, e, mat, pid, lin, ph, hmax,
                                         live)
            _fit_boxes(order, b0, b1, dxc, dyc, rz, y, wx, wy, vol)
    return merged
