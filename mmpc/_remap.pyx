# Eulerian-stage kernels: directional remap of cells and nodes back to the fixed grid (§3).
#
# Layout and geometry factors as in _lagrange.pyx. One sweep = cell advection (mass, energy)
# in one direction, a halo update, then momentum advection on the dual grid in the same
# direction. `first` says whether this is the first sweep of the step: the pre-sweep (Lagrangian)
# volume of a cell is V + div(flux) over both directions in the first sweep and over the sweep's
# own direction in the second (CloverLeaf advec_cell).
#
# One kernel serves both directions. It works on lines: rows in the x sweep; the y sweep passes
# every array transposed, so a line is a column (Direction holds the sweep direction's cell
# volumes and widths in that frame, and the lines and nodes it updates). Lines are independent
# (a line's update reads only that line of the arrays it writes), so the kernels walk them in
# memory order: line by line where a line is contiguous, else face by face across all the lines
# (the y sweep's transposed arrays are contiguous across lines; a walk of the whole block's width
# streams best: chunks of 32 or 128 lines cost the y sweeps 1.3-1.6x at 960^2). Walking across,
# the momentum sweep goes along the lines once, keeping the last RING positions of every line
# (_mom_window) instead of a plane of work per quantity. The result does not depend on the walk.
# The lines are cut into one block per thread (cut(): equal blocks at multiples of 8 lines), so
# the result does not depend on the thread count either. The bodies are compiled for either
# memory order (the fused type `lines`).
#
# order == 1: donor cell; order == 2: donor cell plus the van Leer-type limited correction of
# CloverLeaf (the paper's §2.1a), with Courant number sigma of volume (density) or mass (energy);
# order == 3: PPM (Colella & Woodward 1984; docs/method.md, "PPM remap"): the donor's monotonised
# parabola in the sweep's volume (density) or mass (energy, velocity) coordinate, averaged over
# the part that crosses the face; where a stencil width is not positive, order 2.
# Stencil indices outside the arrays are clamped (they only ever touch ghost values).

import numpy as np

from cython.parallel cimport prange
from libc.math cimport fabs

from mmpc._inline cimport (blocks, clamp, cut, floored, limited, positive5, ppm_face, swept_volume,
                           walk)

ctypedef double[:, ::1] rows   # a line is contiguous in memory (the x sweep)
ctypedef double[::1, :] cols   # lines are adjacent in memory (the y sweep's transposed views)
ctypedef fused lines:          # the sweeps' bodies are compiled for either memory order
    rows
    cols

# the momentum sweep's work per node of a line (MomentumWork)
cdef enum:
    NFLUX   # dual-face mass flux at cell centre j (between nodes j and j + 1)
    MPRE    # node mass before the sweep
    MPOST   # node mass after it
    FUX     # x-velocity flux through dual face j
    FUY     # y-velocity flux
    FKE     # kinetic-energy flux
    NWORK

cdef enum:
    RING = 8  # the walk across the lines: a window of positions along them (j & (RING - 1))


cdef class Direction:
    """One sweep direction in its line frame (the y sweep's arrays are the x sweep's transposed):
    vol[line, cell] the cell volumes, (dxc dyc) rc evaluated in that order; width[cell] the cell
    widths along a line (dxc for x, dyc for y); cells = (r0, r1) the lines whose cells the sweep
    advects; nodes = (r0, r1, j0, j1) the node lines [r0, r1) and nodes [j0, j1) along them whose
    velocities it updates."""
    cdef readonly object vol
    cdef readonly double[::1] width
    cdef readonly Py_ssize_t c0, c1, n0, n1, j0, j1

    def __init__(self, vol, double[::1] width, cells, nodes):
        self.vol = vol
        self.width = width
        self.c0, self.c1 = cells
        self.n0, self.n1, self.j0, self.j1 = nodes


cdef class MomentumWork:
    """advect_mom's work, allocated once for lines of up to n nodes and `threads` threads: per
    node j of a line the NWORK quantities of the enum above. `line` (NWORK, threads, n rounded
    up to rows of 128 bytes): thread t's line at row t, for a walk line by line; `ring`
    (NWORK, RING, n): the last RING positions of every line, for the walk across the lines
    (_mom_window; each thread's block of lines at its own places, line r at r - the first)."""
    cdef readonly object line, ring
    cdef readonly int threads

    def __init__(self, Py_ssize_t n, int threads=1):
        self.threads = threads
        self.line = np.zeros((NWORK, threads, (n + 15) // 16 * 16))  # rows of 128 bytes
        self.ring = np.zeros((NWORK, RING, n))


cdef inline bint along_lines(a):
    """Whether a line (a row of the array a) is contiguous in memory: then the walk goes line by
    line (every array of a sweep is in the same memory order, or the call refuses it)."""
    return a.strides[1] <= a.strides[0]


def advect_cells(bint first, int order, Direction d, rho, e, own, other, mf, ef,
                 int threads=1):
    """One sweep of cell mass and energy on the lines [d.c0, d.c1), all cells along them, in
    `threads` blocks of lines on as many threads.

    rho, e (lines, cells): updated in place (Lagrangian -> remapped in this direction).
    own (lines, cells + 1), other (lines + 1, cells): the step's face volume fluxes in this
    direction and in the other one. mf, ef (lines, cells + 1): this direction's face mass and
    energy fluxes (out). Every array of doubles, rows contiguous (x) or columns (y, transposed).
    """
    if along_lines(rho):
        _cells[rows](first, order, d.c0, d.c1, d.vol, d.width, rho, e, own, other, mf, ef,
                     threads)
    else:
        _cells[cols](first, order, d.c0, d.c1, d.vol, d.width, rho, e, own, other, mf, ef,
                     threads)


cdef void _cells(bint first, int order, Py_ssize_t r0, Py_ssize_t r1, lines vol,
                 double[::1] width, lines rho, lines e, lines own, lines other, lines mf,
                 lines ef, int threads) noexcept:
    """advect_cells on the lines [r0, r1), cut into a block per thread."""
    cdef Py_ssize_t t, nb = blocks(threads, r0, r1)
    if nb <= 1:
        with nogil:
            _cell_lines(first, order, r0, r1, vol, width, rho, e, own, other, mf, ef)
        return
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _cell_lines(first, order, cut(r0, r1, t, nb), cut(r0, r1, t + 1, nb), vol, width,
                        rho, e, own, other, mf, ef)


cdef void _cell_lines(bint first, int order, Py_ssize_t r0, Py_ssize_t r1, lines vol,
                      double[::1] width, lines rho, lines e, lines own, lines other, lines mf,
                      lines ef) noexcept nogil:
    """advect_cells on the lines [r0, r1): fluxes, then cells, a line at a time, or of all the
    lines together where they are adjacent in memory."""
    cdef Py_ssize_t c0 = r0, c1
    while c0 < r1:
        c1 = c0 + 1 if lines is rows else r1
        _cell_fluxes(first, order, c0, c1, vol, width, rho, e, own, other, mf, ef)
        _cell_update(first, c0, c1, vol, rho, e, own, other, mf, ef)
        c0 = c1


cdef void _cell_fluxes(bint first, int order, Py_ssize_t c0, Py_ssize_t c1, lines vol,
                       double[::1] width, lines rho, lines e, lines own, lines other, lines mf,
                       lines ef) noexcept nogil:
    """mf, ef on every face of the lines [c0, c1)."""
    cdef bint along = lines is rows
    cdef Py_ssize_t NC = rho.shape[1], a, b, r = 0, j = 0, don, up, dn, dif, q, c
    cdef Py_ssize_t outer = c1 - c0 if along else NC + 1, inner = NC + 1 if along else c1 - c0
    cdef double f, pv, sig, lim, wr
    cdef double ra[5]
    cdef double ea[5]
    cdef double wv[5]
    cdef double wm[5]
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            f = own[r, j]
            if f > 0.0:
                don = clamp(j - 1, NC); up = clamp(j - 2, NC); dn = clamp(j, NC); dif = don
            else:
                don = clamp(j, NC); up = clamp(j + 1, NC); dn = clamp(j - 1, NC); dif = up
            if order == 1 or rho[r, don] <= 0.0:
                mf[r, j] = f * rho[r, don]
                ef[r, j] = mf[r, j] * e[r, don]
                continue
            if order == 3:
                for q in range(5):
                    c = clamp(don - 2 + q, NC)
                    ra[q] = rho[r, c]
                    ea[q] = e[r, c]
                    wv[q] = swept_volume(first, vol, own, other, r, c)
                    wm[q] = ra[q] * wv[q]
                if positive5(wv) and positive5(wm):
                    mf[r, j] = f * ppm_face(ra, wv, fabs(f) / wv[2], f > 0.0)
                    ef[r, j] = mf[r, j] * ppm_face(ea, wm, fabs(mf[r, j]) / wm[2], f > 0.0)
                    continue
            pv = swept_volume(first, vol, own, other, r, don)
            sig = fabs(f) / pv
            wr = width[don] / width[dif]
            lim = limited(rho[r, up], rho[r, don], rho[r, dn], sig, wr)
            mf[r, j] = f * (rho[r, don] + lim)
            sig = fabs(mf[r, j]) / (rho[r, don] * pv)
            lim = limited(e[r, up], e[r, don], e[r, dn], sig, wr)
            ef[r, j] = mf[r, j] * (e[r, don] + lim)


cdef void _cell_update(bint first, Py_ssize_t c0, Py_ssize_t c1, lines vol, lines rho, lines e,
                       lines own, lines other, lines mf, lines ef) noexcept nogil:
    """rho, e of every cell of the lines [c0, c1) from their faces' fluxes."""
    cdef bint along = lines is rows
    cdef Py_ssize_t NC = rho.shape[1], a, b, r = 0, j = 0
    cdef Py_ssize_t outer = c1 - c0 if along else NC, inner = NC if along else c1 - c0
    cdef double pv, m_pre, m_post, v_post, dvo
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            dvo = other[r + 1, j] - other[r, j] if first else 0.0
            pv = vol[r, j] + own[r, j + 1] - own[r, j] + dvo
            v_post = pv + own[r, j] - own[r, j + 1]
            m_pre = rho[r, j] * pv
            m_post = m_pre + mf[r, j] - mf[r, j + 1]
            if m_post > 0.0:
                e[r, j] = (e[r, j] * m_pre + ef[r, j] - ef[r, j + 1]) / m_post
            rho[r, j] = m_post / v_post


cdef inline double mom_limited(double up, double don, double down, double sigma,
                               double w, double wdif) noexcept nogil:
    cdef double duw = don - up, ddw = down - don, a, b, c
    if duw * ddw <= 0.0:
        return 0.0
    a = fabs(duw)
    b = fabs(ddw)
    c = w * ((2.0 - sigma) * b / w + (1.0 + sigma) * a / wdif) / 6.0
    if b < a: a = b
    if c < a: a = c
    return (1.0 - sigma) * (a if ddw > 0.0 else -a)


cdef inline double defect_bounded(double dk, double kpre, double knew, double fkl, double fl,
                                  double fkr, double fr) noexcept nogil:
    """The kinetic-energy defect per unit node mass dk, held within what mixing the velocities
    involved can lose or gain: |dk| <= 2 max |u|^2 over the node's old and new velocity and the
    two faces' flux velocities (|a|^2 = 2 fke / f). A defect is a mixing variance, at most
    2 max |u|^2; beyond that it is the round-off of a near-massless node, which the bound keeps
    from reaching the cells' energy (tests/stability/test_hard_cases.py,
    test_shell_grid_220_near_massless_node). A mixing variance is never clipped. A defect
    within 2 max(kpre, knew) is within the bound whatever the fluxes add to it: returned
    without their divisions (the same value)."""
    cdef double u2 = kpre if kpre > knew else knew
    if -2.0 * u2 <= dk <= 2.0 * u2:
        return dk
    if fl != 0.0 and 2.0 * fkl / fl > u2:
        u2 = 2.0 * fkl / fl
    if fr != 0.0 and 2.0 * fkr / fr > u2:
        u2 = 2.0 * fkr / fr
    u2 = 2.0 * u2
    if dk > u2:
        return u2
    if dk < -u2:
        return -u2
    return dk


cdef inline bint outflow_exceeds(double fl, double fr, double mpre) noexcept nogil:
    """The dual-grid fluxes take more out of the node than it held (a nearly massless node at a
    free surface): the update is then no longer a convex combination of velocities."""
    cdef double out = 0.0
    if fl < 0.0: out -= fl
    if fr > 0.0: out += fr
    return out > mpre


cdef inline double bounded(double u, double old, double Fl, double fl, double Fr,
                           double fr) noexcept nogil:
    """Clamp u into the range of the old velocity and the velocities flowing in (F / f)."""
    cdef double lo = old, hi = old, a
    if fl > 0.0:
        a = Fl / fl
        if a < lo: lo = a
        if a > hi: hi = a
    if fr < 0.0:
        a = Fr / fr
        if a < lo: lo = a
        if a > hi: hi = a
    if u < lo: return lo
    if u > hi: return hi
    return u


cdef inline double start_volume(bint first, lines vol, lines other, Py_ssize_t r,
                                Py_ssize_t j) noexcept nogil:
    """Cell j of line r's volume once this sweep's cell advection is done: its volume, and in
    the first sweep the other direction's flux divergence on top."""
    cdef double v = vol[r, j]
    if first:
        v = v + other[r + 1, j] - other[r, j]
    return v


def advect_mom(bint first, int order, bint ke_fix, Direction d, MomentumWork work, rho, ux, uy,
               other, mf, dk):
    """One sweep of node momentum on the node lines [d.n0, d.n1), nodes [d.j0, d.j1) of each,
    on the dual grid.

    rho (lines, cells): cells after this sweep's cell advection (halo updated). mf (lines,
    cells + 1): this sweep's mass fluxes; other (lines + 1, cells): the other direction's face
    volume fluxes. ux, uy, dk (lines + 1, cells + 1): nodes; ux, uy stay the x and y velocity
    in either direction. Every array of doubles, rows contiguous (x) or columns (y, transposed).
    Node mass flux through the dual face at cell centre j: 1/4 of the four face fluxes around
    it; node masses before/after from the cells' post-sweep masses; limited upwind velocity.
    work: the per-line work (MomentumWork).
    ke_fix: the kinetic energy the remap loses at a node, per unit node mass, goes to dk (given
    the same limited upwind velocities as the momentum flux, so the sum of kinetic and internal
    energy is conserved); ke_to_cells hands it to the cells.
    """
    cdef bint along = along_lines(ux)
    w = work.line
    if w.shape[2] < ux.shape[1] or w.shape[1] < work.threads or work.ring.shape[2] < ux.shape[0]:
        raise ValueError(f"MomentumWork for {w.shape[1]} threads, lines of {w.shape[2]} nodes "
                         f"and {work.ring.shape[2]} lines, given {work.threads} threads, "
                         f"{ux.shape[0]} lines of {ux.shape[1]} nodes")
    if along:
        _mom[rows](first, order, ke_fix, d, rho, ux, uy, other, mf, dk, *w, work.ring, False,
                   work.threads)
    else:  # the window: the line work goes unused (seen across, as the arrays are)
        _mom[cols](first, order, ke_fix, d, rho, ux, uy, other, mf, dk, *[a.T for a in w],
                   work.ring, True, work.threads)


cdef void _mom(bint first, int order, bint ke_fix, Direction d, lines rho, lines ux, lines uy,
               lines other, lines mf, lines dk, lines nflux, lines mpre, lines mpost, lines fux,
               lines fuy, lines fke, double[:, :, ::1] ring, bint window,
               int threads) except *:
    """advect_mom on the node lines [d.n0, d.n1), cut into a block per thread; thread t's work
    line is row t (a line at a time), or line r's is row r - d.n0 (all lines together)."""
    cdef lines vol = d.vol
    cdef double[::1] width = d.width
    cdef Py_ssize_t t, r0 = d.n0, r1 = d.n1, j0 = d.j0, j1 = d.j1, wo
    cdef Py_ssize_t nb = blocks(threads, r0, r1)
    if nb <= 1:
        with nogil:
            _mom_lines(first, order, ke_fix, r0, r1, 0, j0, j1, vol, width, rho, ux, uy, other,
                       mf, dk, nflux, mpre, mpost, fux, fuy, fke, ring, window)
        return
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            wo = t if lines is rows else cut(r0, r1, t, nb) - r0
            _mom_lines(first, order, ke_fix, cut(r0, r1, t, nb), cut(r0, r1, t + 1, nb), wo,
                       j0, j1, vol, width, rho, ux, uy, other, mf, dk, nflux, mpre, mpost, fux,
                       fuy, fke, ring, window)


cdef void _mom_lines(bint first, int order, bint ke_fix, Py_ssize_t r0, Py_ssize_t r1,
                     Py_ssize_t wo, Py_ssize_t j0, Py_ssize_t j1, lines vol, double[::1] width,
                     lines rho, lines ux, lines uy, lines other, lines mf, lines dk, lines nflux,
                     lines mpre, lines mpost, lines fux, lines fuy, lines fke,
                     double[:, :, ::1] ring, bint window) noexcept nogil:
    """advect_mom on the node lines [r0, r1), a line at a time or all together (work line
    w = r - c0 + wo for a walk from line c0): node masses, fluxes, then velocities, in three
    passes (along the lines) or in one window (`window`, the walk across them: advect_mom
    passes it as a value, not as `lines is cols`, since either memory order's body keeps both
    ways and a compile-time branch would leave each body's other work unused)."""
    cdef Py_ssize_t c0 = r0, c1
    while c0 < r1:
        c1 = c0 + 1 if lines is rows else r1
        if window:
            _mom_window(first, order, ke_fix, c0, c1, wo, j0, j1, vol, width, rho, ux, uy,
                        other, mf, dk, ring)
        else:
            _node_masses(first, c0, c1, wo, vol, rho, other, mf, nflux, mpre, mpost)
            _mom_fluxes(order, c0, c1, wo, j0, j1, width, ux, uy, nflux, mpre, fux, fuy, fke)
            _mom_update(ke_fix, c0, c1, wo, j0, j1, ux, uy, dk, nflux, mpre, mpost, fux, fuy,
                        fke)
        c0 = c1


cdef void _mom_window(bint first, int order, bint ke_fix, Py_ssize_t c0, Py_ssize_t c1,
                      Py_ssize_t wo, Py_ssize_t j0, Py_ssize_t j1, lines vol, double[::1] width,
                      lines rho, lines ux, lines uy, lines other, lines mf, lines dk,
                      double[:, :, ::1] ring) noexcept nogil:
    """advect_mom on the lines [c0, c1) in one pass along them (work line w = r - c0 + wo):
    at position p, node p's masses and dual face p's mass flux, then dual face p - 3's fluxes
    (they read nodes up to p), then node p - 5's velocity (after every face that reads it:
    faces n - 3 .. n + 2 read node n). The quantities of _node_masses, _mom_fluxes and
    _mom_update, computed alike, live in a ring of RING positions (ring[q, j & (RING - 1), w]):
    the last seven positions are all any of them reads."""
    cdef Py_ssize_t NC = rho.shape[1], NN = NC + 1, p, s, sm, f, n, r, w, don, q
    cdef double mp
    cdef double wq[5]
    cdef double fl[3]
    for p in range(NN + 5):
        if p < NN:
            s = p & (RING - 1)
            sm = (p - 1) & (RING - 1)
            for r in range(c0, c1):
                w = r - c0 + wo
                if p < NC:
                    ring[NFLUX, s, w] = 0.25 * (mf[r - 1, p] + mf[r, p]
                                                + mf[r - 1, p + 1] + mf[r, p + 1])
                if 1 <= p < NC:
                    mp = 0.25 * (rho[r - 1, p - 1] * start_volume(first, vol, other, r - 1, p - 1)
                                 + rho[r - 1, p] * start_volume(first, vol, other, r - 1, p)
                                 + rho[r, p - 1] * start_volume(first, vol, other, r, p - 1)
                                 + rho[r, p] * start_volume(first, vol, other, r, p))
                    ring[MPOST, s, w] = mp
                    ring[MPRE, s, w] = mp - ring[NFLUX, sm, w] + ring[NFLUX, s, w]
                    if p == 1:  # the first node copies its neighbour
                        ring[MPOST, 0, w] = ring[MPOST, s, w]
                        ring[MPRE, 0, w] = ring[MPRE, s, w]
                if p == NN - 1:  # the last node copies its neighbour
                    ring[MPOST, s, w] = ring[MPOST, sm, w]
                    ring[MPRE, s, w] = ring[MPRE, sm, w]
        f = p - 3
        if j0 - 1 <= f < j1:
            s = f & (RING - 1)
            for r in range(c0, c1):
                w = r - c0 + wo
                don = f + 1 if ring[NFLUX, s, w] < 0.0 else f
                for q in range(5 if order == 3 else 0):
                    wq[q] = ring[MPRE, clamp(don - 2 + q, NN) & (RING - 1), w]
                wq[2] = ring[MPRE, don & (RING - 1), w]
                face_velocity(order, ring[NFLUX, s, w], r, f, NN, width, ux, uy, wq, fl)
                ring[FUX, s, w] = fl[0]; ring[FUY, s, w] = fl[1]; ring[FKE, s, w] = fl[2]
        n = p - 5
        if j0 <= n < j1:
            s = n & (RING - 1)
            sm = (n - 1) & (RING - 1)
            for r in range(c0, c1):
                w = r - c0 + wo
                node_velocity(ke_fix, ring[MPOST, s, w], ring[MPRE, s, w], ring[NFLUX, sm, w],
                              ring[NFLUX, s, w], ring[FUX, sm, w], ring[FUX, s, w],
                              ring[FUY, sm, w], ring[FUY, s, w], ring[FKE, sm, w],
                              ring[FKE, s, w], &ux[r, n], &uy[r, n], &dk[r, n])


cdef void _node_masses(bint first, Py_ssize_t c0, Py_ssize_t c1, Py_ssize_t wo, lines vol,
                       lines rho, lines other, lines mf, lines nflux, lines mpre,
                       lines mpost) noexcept nogil:
    """Lines [c0, c1) (work line r - c0 + wo): the dual-face mass fluxes and the node masses
    before and after the sweep, on every node of the line (the end nodes copy their neighbours)."""
    cdef bint along = lines is rows
    cdef Py_ssize_t NC = rho.shape[1], NN = NC + 1, nl = c1 - c0, a, b, r = 0, j = 0, w
    cdef Py_ssize_t outer = nl if along else NC, inner = NC if along else nl
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            nflux[r - c0 + wo, j] = 0.25 * (mf[r - 1, j] + mf[r, j]
                                            + mf[r - 1, j + 1] + mf[r, j + 1])
    outer = nl if along else NC - 1
    inner = NC - 1 if along else nl
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            j += 1
            w = r - c0 + wo
            mpost[w, j] = 0.25 * (rho[r - 1, j - 1] * start_volume(first, vol, other, r - 1, j - 1)
                                  + rho[r - 1, j] * start_volume(first, vol, other, r - 1, j)
                                  + rho[r, j - 1] * start_volume(first, vol, other, r, j - 1)
                                  + rho[r, j] * start_volume(first, vol, other, r, j))
            mpre[w, j] = mpost[w, j] - nflux[w, j - 1] + nflux[w, j]
    for w in range(wo, wo + nl):
        mpost[w, 0] = mpost[w, 1]; mpre[w, 0] = mpre[w, 1]
        mpost[w, NN - 1] = mpost[w, NN - 2]; mpre[w, NN - 1] = mpre[w, NN - 2]


cdef void _mom_fluxes(int order, Py_ssize_t c0, Py_ssize_t c1, Py_ssize_t wo, Py_ssize_t j0,
                      Py_ssize_t j1, double[::1] width, lines ux, lines uy, lines nflux,
                      lines mpre, lines fux, lines fuy, lines fke) noexcept nogil:
    """Lines [c0, c1): the velocity and kinetic-energy fluxes through the dual faces
    [j0 - 1, j1) (face_velocity)."""
    cdef bint along = lines is rows
    cdef Py_ssize_t NN = ux.shape[1], a, b, r = 0, j = 0, w, don, q
    cdef Py_ssize_t outer = c1 - c0 if along else j1 - j0 + 1
    cdef Py_ssize_t inner = j1 - j0 + 1 if along else c1 - c0
    cdef double wq[5]
    cdef double f[3]
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            j += j0 - 1
            w = r - c0 + wo
            don = j + 1 if nflux[w, j] < 0.0 else j
            for q in range(5 if order == 3 else 0):
                wq[q] = mpre[w, clamp(don - 2 + q, NN)]
            wq[2] = mpre[w, don]
            face_velocity(order, nflux[w, j], r, j, NN, width, ux, uy, wq, f)
            fux[w, j] = f[0]; fuy[w, j] = f[1]; fke[w, j] = f[2]


cdef inline void face_velocity(int order, double nf, Py_ssize_t r, Py_ssize_t j, Py_ssize_t NN,
                               double[::1] width, lines ux, lines uy, double* wq,
                               double* f) noexcept nogil:
    """Dual face j of line r (between nodes j and j + 1), its mass flux nf: f = its x-velocity,
    y-velocity and kinetic-energy fluxes from the limited upwind velocity. wq: the node masses
    before the sweep at the five nodes around the donor don (j + 1 where nf < 0, else j),
    clamped to the line (order 3; else only wq[2], the donor's)."""
    cdef Py_ssize_t NC = NN - 1, don, up, dn, q, c
    cdef double sig, wd, wdif, ax, ay
    cdef double xa[5]
    cdef double ya[5]
    cdef bint done = False
    if nf < 0.0:
        don = j + 1; up = clamp(j + 2, NN); dn = j
        wdif = width[clamp(j + 1, NC)]
    else:
        don = j; up = clamp(j - 1, NN); dn = j + 1
        wdif = width[clamp(j - 1, NC)]
    ax = ux[r, don]
    ay = uy[r, don]
    if order == 3:
        for q in range(5):
            c = clamp(don - 2 + q, NN)
            xa[q] = ux[r, c]
            ya[q] = uy[r, c]
        if positive5(wq):
            sig = fabs(nf) / wq[2]
            ax = ppm_face(xa, wq, sig, nf >= 0.0)
            ay = ppm_face(ya, wq, sig, nf >= 0.0)
            done = True
    if not done and order >= 2 and wq[2] > 0.0:
        sig = fabs(nf) / wq[2]
        if sig > 1.0: sig = 1.0
        wd = width[j]
        ax = ax + mom_limited(ux[r, up], ux[r, don], ux[r, dn], sig, wd, wdif)
        ay = ay + mom_limited(uy[r, up], uy[r, don], uy[r, dn], sig, wd, wdif)
    f[0] = nf * ax
    f[1] = nf * ay
    f[2] = 0.5 * (f[0] * ax + f[1] * ay)


cdef void _mom_update(bint ke_fix, Py_ssize_t c0, Py_ssize_t c1, Py_ssize_t wo, Py_ssize_t j0,
                      Py_ssize_t j1, lines ux, lines uy, lines dk, lines nflux, lines mpre,
                      lines mpost, lines fux, lines fuy, lines fke) noexcept nogil:
    """Lines [c0, c1): the velocities of the nodes [j0, j1) (node_velocity)."""
    cdef bint along = lines is rows
    cdef Py_ssize_t a, b, r = 0, j = 0, w
    cdef Py_ssize_t outer = c1 - c0 if along else j1 - j0, inner = j1 - j0 if along else c1 - c0
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            j += j0
            w = r - c0 + wo
            node_velocity(ke_fix, mpost[w, j], mpre[w, j], nflux[w, j - 1], nflux[w, j],
                          fux[w, j - 1], fux[w, j], fuy[w, j - 1], fuy[w, j], fke[w, j - 1],
                          fke[w, j], &ux[r, j], &uy[r, j], &dk[r, j])


cdef inline void node_velocity(bint ke_fix, double m, double mpre, double fl, double fr,
                               double fxl, double fxr, double fyl, double fyr, double fkl,
                               double fkr, double* u, double* v, double* dk) noexcept nogil:
    """A node's velocity (u, v in place) after the sweep, from its mass m after and mpre before
    it and the mass, velocity and kinetic-energy fluxes through its dual faces on either side
    (left: fl, fxl, fyl, fkl); with ke_fix, dk = its kinetic-energy defect."""
    cdef double kpre, nx_, ny_, ox, oy
    if m <= 0.0:  # no mass around the node (void): no velocity
        u[0] = 0.0
        v[0] = 0.0
        if ke_fix:
            dk[0] = 0.0
    elif m > 0.0:
        # u_new m_post = u m_pre + F_in - F_out with m_pre = m_post - f_in + f_out,
        # written as an increment: exact (no round-off) for a uniform velocity
        ox = u[0]
        oy = v[0]
        nx_ = ox + (fxl - ox * fl - fxr + ox * fr) / m
        ny_ = oy + (fyl - oy * fl - fyr + oy * fr) / m
        if outflow_exceeds(fl, fr, mpre):
            nx_ = bounded(nx_, ox, fxl, fl, fxr, fr)
            ny_ = bounded(ny_, oy, fyl, fl, fyr, fr)
        u[0] = nx_
        v[0] = ny_
        if ke_fix:
            kpre = ox * ox + oy * oy
            dk[0] = defect_bounded(0.5 * (kpre - nx_ * nx_ - ny_ * ny_) + (
                fkl - 0.5 * fl * kpre - fkr + 0.5 * fr * kpre) / m,
                kpre, nx_ * nx_ + ny_ * ny_, fkl, fl, fkr, fr)


def ke_to_cells(double[:, ::1] dk, double[:, ::1] e, double[:, ::1] rho, double[:, ::1] vol,
                bint floor, int k0, int k1, int i0, int i1, double[::1] row_added,
                int threads=1):
    """Cells [k0, k1) x [i0, i1) take the mean of their four corners' kinetic-energy defect
    (per unit node mass): with node mass = 1/4 of the surrounding cell masses this returns to
    the cells exactly the kinetic energy the momentum remap lost. With `floor`, a negative
    share never takes e below 0 (the second-order remap's defect is not sign-definite, and cold
    gas has nothing to give); returns the energy that added (mass x the part not taken): each
    row's sum (row_added[k], work of at least k1 rows) summed over the rows in order, so the
    figure does not depend on the threads."""
    cdef Py_ssize_t t, k, nb = blocks(threads, k0, k1)
    cdef double added = 0.0
    if row_added.shape[0] < k1:
        raise ValueError(f"row_added for {row_added.shape[0]} rows, given {k1}")
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _ke_to_cells(dk, e, rho, vol, floor, cut(k0, k1, t, nb), cut(k0, k1, t + 1, nb),
                         i0, i1, row_added)
        for k in range(k0, k1):
            added = added + row_added[k]
    return added


cdef void _ke_to_cells(double[:, ::1] dk, double[:, ::1] e, double[:, ::1] rho,
                       double[:, ::1] vol, bint floor, Py_ssize_t k0, Py_ssize_t k1,
                       Py_ssize_t i0, Py_ssize_t i1, double[::1] row_added) noexcept nogil:
    """ke_to_cells on the rows [k0, k1)."""
    cdef Py_ssize_t k, i
    cdef double de, radd
    for k in range(k0, k1):
        radd = 0.0
        for i in range(i0, i1):
            de = 0.25 * (dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1])
            if floor:
                de = floored(e[k, i], de)
                radd = radd + rho[k, i] * vol[k, i] * (de - 0.25 * (
                    dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1]))
            e[k, i] += de
        row_added[k] = radd
