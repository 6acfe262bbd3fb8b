# The merge's exact join across lineages (docs/method.md, "Merging", step 1b): a material's
# boxes of one state in a cell as the fewest horizontal slabs of their union (_repartition),
# and what one state is (_same_state). Inlines cimported by _pmerge.pyx (nogil).

from libc.math cimport fabs, fmax, fmin

# exact re-partition (_repartition): at most this many particles of a material in a cell are
# re-partitioned (more are left to the cap); two edges closer than SNAP of the cell's width are
# one edge, at their mean: a cut's round-off is ~1e-15 of the coordinates, but the boxes' areas
# following their volumes (merge, 3.) move edges apart by ~1e-11 of a cell a step, which this
# heals before it grows (a real edge is a flux's width, >~ 1e-3 of a cell, from another);
# two states within SAME of each other (relative) are one state (their round-off grows by
# ~1e-14 a step; two states a wave made differ by far more)
cdef enum:
    MAXR = 48
cdef extern from *:
    """
    #define MMPC_SNAP 1e-8
    #define MMPC_SAME 1e-9
    """
    const double SNAP "MMPC_SNAP"
    const double SAME "MMPC_SAME"


cdef inline bint _near(double a, double b) noexcept nogil:
    return fabs(a - b) <= SAME * (fabs(a) if fabs(a) > fabs(b) else fabs(b))


cdef inline bint _same_state(Py_ssize_t p, Py_ssize_t q, double[::1] rho, double[::1] e,
                             double[:, ::1] ph) noexcept nogil:
    """p and q hold one thermodynamic state and one history (to SAME): a join across
    lineages must not blend what the particles record (a label joined every step diffuses
    as a grid field would; docs/decisions.md, "A merge that changes neither shape nor
    state")."""
    cdef Py_ssize_t v
    if not (_near(rho[p], rho[q]) and _near(e[p], e[q])):
        return False
    for v in range(ph.shape[0]):
        if not _near(ph[v, p], ph[v, q]):
            return False
    return True


cdef inline int _snap(double* v, int n, double tol, double* rep) noexcept nogil:
    """Sort v[0:n] (insertion) and write the distinct values to rep (values within tol of the
    first of a cluster are one: their mean); returns how many."""
    cdef int a, b, m = 0
    cdef double t
    for a in range(1, n):
        t = v[a]
        b = a - 1
        while b >= 0 and v[b] > t:
            v[b + 1] = v[b]
            b -= 1
        v[b + 1] = t
    cdef int first = 0
    for a in range(n + 1):
        if a == n or v[a] - v[first] > tol:  # v[first:a] is one value: their mean
            t = 0.0
            for b in range(first, a):
                t += v[b]
            rep[m] = t / (a - first)
            m += 1
            first = a
            if a == n:
                break
    return m


cdef inline int _index(double x, double* rep, int m, double tol) noexcept nogil:
    """The value of rep nearest to x (within tol), or -1."""
    cdef int a, best = -1
    cdef double d, dbest = tol
    for a in range(m):
        d = fabs(x - rep[a])
        if d <= dbest:
            dbest = d
            best = a
    return best


cdef inline Py_ssize_t _repartition(Py_ssize_t* idx, int n, double xlo, double xhi, double ylo,
                             double yhi, bint rz,
                             double[::1] x, double[::1] y, double[::1] wx, double[::1] wy,
                             double[::1] vol, double[::1] rho, double[::1] e,
                             double[:, ::1] ph, int[::1] hmax) noexcept nogil:
    """Particles idx[0:n] of one material and one state in a cell, whose boxes do not overlap,
    as the fewest horizontal slabs of their union: the union cut at every box's lower and upper
    edge into bands, a band's covered runs along x, and bands with the same runs stacked into
    one box. Where that is fewer boxes, the first particles take them (volumes by their
    measure, the state kept: mass, energy and volume exact) and the rest get vol = 0. Returns
    the number merged away (0: overlapping boxes, too many, or nothing to gain)."""
    cdef double xs[2 * MAXR]
    cdef double ys[2 * MAXR]
    cdef double xr[2 * MAXR]
    cdef double yr[2 * MAXR]
    cdef int x0[MAXR]
    cdef int x1[MAXR]
    cdef int y0[MAXR]
    cdef int y1[MAXR]
    cdef unsigned char cov[2 * MAXR]
    cdef unsigned char prev[2 * MAXR]
    cdef double bx0[MAXR]
    cdef double bx1[MAXR]
    cdef double by0[MAXR]
    cdef double by1[MAXR]
    cdef int a, b, j, nx, ny, nb = 0, top = 0, r, same, any_prev
    cdef double tx = SNAP * (xhi - xlo), ty = SNAP * (yhi - ylo), V = 0.0, M = 0.0, E = 0.0
    cdef double meas, msum = 0.0, H
    cdef Py_ssize_t p, q, v
    if n < 2 or n > MAXR:
        return 0
    for a in range(n):  # overlapping boxes (more than a snap's width both ways): no slabs
        p = idx[a]
        for b in range(a + 1, n):
            q = idx[b]
            if fmin(x[p] + 0.5 * wx[p], x[q] + 0.5 * wx[q]) - \
                    fmax(x[p] - 0.5 * wx[p], x[q] - 0.5 * wx[q]) > tx and \
                    fmin(y[p] + 0.5 * wy[p], y[q] + 0.5 * wy[q]) - \
                    fmax(y[p] - 0.5 * wy[p], y[q] - 0.5 * wy[q]) > ty:
                return 0
    for a in range(n):
        p = idx[a]
        xs[2 * a] = x[p] - 0.5 * wx[p]
        xs[2 * a + 1] = x[p] + 0.5 * wx[p]
        ys[2 * a] = y[p] - 0.5 * wy[p]
        ys[2 * a + 1] = y[p] + 0.5 * wy[p]
    nx = _snap(xs, 2 * n, tx, xr)
    ny = _snap(ys, 2 * n, ty, yr)
    for a in range(n):
        p = idx[a]
        x0[a] = _index(x[p] - 0.5 * wx[p], xr, nx, tx)
        x1[a] = _index(x[p] + 0.5 * wx[p], xr, nx, tx)
        y0[a] = _index(y[p] - 0.5 * wy[p], yr, ny, ty)
        y1[a] = _index(y[p] + 0.5 * wy[p], yr, ny, ty)
        if x0[a] < 0 or x1[a] < x0[a] or y0[a] < 0 or y1[a] < y0[a]:
            return 0
        # a sliver (thinner than SNAP: round-off of a cut) has no extent of its own: its
        # volume joins the union's (x0 == x1 or y0 == y1 covers no band)
    # bands j = [yr[j], yr[j + 1]); a stack of equal bands is open from start_band[run]
    any_prev = 0
    for j in range(ny):
        for b in range(nx):
            cov[b] = 0
        if j < ny - 1:
            for a in range(n):
                if y0[a] <= j < y1[a]:
                    for b in range(x0[a], x1[a]):
                        if cov[b]:
                            return 0  # overlapping boxes: not one union of slabs
                        cov[b] = 1
        same = any_prev
        if any_prev:
            for b in range(nx):
                if cov[b] != prev[b]:
                    same = 0
                    break
        if same:
            continue
        if any_prev:  # close the stack of prev: one box per run, bands [top, j)
            b = 0
            while b < nx - 1:
                if prev[b]:
                    r = b
                    while r < nx - 1 and prev[r]:
                        r += 1
                    if nb >= n - 1:
                        return 0  # not fewer boxes
                    bx0[nb] = xr[b]; bx1[nb] = xr[r]; by0[nb] = yr[top]; by1[nb] = yr[j]
                    nb += 1
                    b = r
                else:
                    b += 1
        any_prev = 0
        for b in range(nx):
            prev[b] = cov[b]
            if cov[b]:
                any_prev = 1
        top = j
    if nb == 0 or nb >= n:
        return 0
    for a in range(n):
        p = idx[a]
        V += vol[p]
        M += rho[p] * vol[p]
        E += rho[p] * vol[p] * e[p]
    for v in range(ph.shape[0]):  # the slabs' history: the group's (equal to SAME)
        H = ph[v, idx[0]] if hmax[v] else 0.0
        for a in range(n):
            p = idx[a]
            if hmax[v]:
                H = fmax(H, ph[v, p])
            elif M > 0.0:
                H += ph[v, p] * rho[p] * vol[p] / M
            else:
                H = ph[v, p]
        for a in range(nb):
            ph[v, idx[a]] = H
    for a in range(nb):
        meas = (bx1[a] - bx0[a]) * (by1[a] - by0[a])
        if rz:
            meas *= 0.5 * (by0[a] + by1[a])
        msum += meas
    for a in range(n):
        p = idx[a]
        if a >= nb:
            vol[p] = 0.0
            continue
        meas = (bx1[a] - bx0[a]) * (by1[a] - by0[a])
        if rz:
            meas *= 0.5 * (by0[a] + by1[a])
        x[p] = 0.5 * (bx0[a] + bx1[a])
        y[p] = 0.5 * (by0[a] + by1[a])
        wx[p] = bx1[a] - bx0[a]
        wy[p] = by1[a] - by0[a]
        vol[p] = V * meas / msum
        rho[p] = M / V if V > 0.0 else rho[p]
        e[p] = E / M if M > 0.0 else e[p]
    return n - nb
