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
# streams best: chunks of 32 or 128 lines cost the y sweeps 1.3-1.6x at 960^2); the result does
# not depend on the walk. The lines are cut into one block per thread (cut(): equal blocks at
# multiples of 8 lines), so the result does not depend on the thread count either. The bodies are compiled for either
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
    up to rows of 128 bytes): thread t's line at row t, for a walk line by line; `block`
    (NWORK, n, n): every line of the sweep, for a walk face by face across the lines (each
    thread's block of lines at its own rows), quantity q of line w at block[q, w, j], the lines
    adjacent in memory."""
    cdef readonly object line, block
    cdef readonly int threads

    def __init__(self, Py_ssize_t n, int threads=1):
        self.threads = threads
        self.line = np.zeros((NWORK, threads, (n + 15) // 16 * 16))  # rows of 128 bytes
        self.block = np.zeros((NWORK, n, n)).transpose(0, 2, 1)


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
    test_shell_grid_220_near_massless_node). A mixing variance is never clipped."""
    cdef double u2 = kpre if kpre > knew else knew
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
    w = work.line if along else work.block
    if w.shape[2] < ux.shape[1] or w.shape[1] < (work.threads if along else d.n1 - d.n0):
        raise ValueError(f"MomentumWork for lines of {w.shape[2]} nodes, given {ux.shape[1]}")
    if along:
        _mom[rows](first, order, ke_fix, d, rho, ux, uy, other, mf, dk, *w, work.threads)
    else:
        _mom[cols](first, order, ke_fix, d, rho, ux, uy, other, mf, dk, *w, work.threads)


cdef void _mom(bint first, int order, bint ke_fix, Direction d, lines rho, lines ux, lines uy,
               lines other, lines mf, lines dk, lines nflux, lines mpre, lines mpost, lines fux,
               lines fuy, lines fke, int threads) except *:
    """advect_mom on the node lines [d.n0, d.n1), cut into a block per thread; thread t's work
    line is row t (a line at a time), or line r's is row r - d.n0 (all lines together)."""
    cdef lines vol = d.vol
    cdef double[::1] width = d.width
    cdef Py_ssize_t t, r0 = d.n0, r1 = d.n1, j0 = d.j0, j1 = d.j1, wo
    cdef Py_ssize_t nb = blocks(threads, r0, r1)
    if nb <= 1:
        with nogil:
            _mom_lines(first, order, ke_fix, r0, r1, 0, j0, j1, vol, width, rho, ux, uy, other,
                       mf, dk, nflux, mpre, mpost, fux, fuy, fke)
        return
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            wo = t if lines is rows else cut(r0, r1, t, nb) - r0
            _mom_lines(first, order, ke_fix, cut(r0, r1, t, nb), cut(r0, r1, t + 1, nb), wo,
                       j0, j1, vol, width, rho, ux, uy, other, mf, dk, nflux, mpre, mpost, fux,
                       fuy, fke)


cdef void _mom_lines(bint first, int order, bint ke_fix, Py_ssize_t r0, Py_ssize_t r1,
                     Py_ssize_t wo, Py_ssize_t j0, Py_ssize_t j1, lines vol, double[::1] width,
                     lines rho, lines ux, lines uy, lines other, lines mf, lines dk, lines nflux,
                     lines mpre, lines mpost, lines fux, lines fuy, lines fke) noexcept nogil:
    """advect_mom on the node lines [r0, r1), a line at a time or all together (work line
    w = r - c0 + wo for a walk from line c0): node masses, fluxes, then velocities."""
    cdef Py_ssize_t c0 = r0, c1
    while c0 < r1:
        c1 = c0 + 1 if lines is rows else r1
        _node_masses(first, c0, c1, wo, vol, rho, other, mf, nflux, mpre, mpost)
        _mom_fluxes(order, c0, c1, wo, j0, j1, width, ux, uy, nflux, mpre, fux, fuy, fke)
        _mom_update(ke_fix, c0, c1, wo, j0, j1, ux, uy, dk, nflux, mpre, mpost, fux, fuy, fke)
        c0 = c1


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
    [j0 - 1, j1) from the limited upwind velocity."""
    cdef bint along = lines is rows
    cdef Py_ssize_t NN = ux.shape[1], NC = NN - 1, a, b, r = 0, j = 0, w, don, up, dn, q, c
    cdef Py_ssize_t outer = c1 - c0 if along else j1 - j0 + 1
    cdef Py_ssize_t inner = j1 - j0 + 1 if along else c1 - c0
    cdef double sig, wd, wdif, ax, ay, nf
    cdef double wq[5]
    cdef double xa[5]
    cdef double ya[5]
    cdef bint done
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            j += j0 - 1
            w = r - c0 + wo
            nf = nflux[w, j]
            if nf < 0.0:
                don = j + 1; up = clamp(j + 2, NN); dn = j
                wdif = width[clamp(j + 1, NC)]
            else:
                don = j; up = clamp(j - 1, NN); dn = j + 1
                wdif = width[clamp(j - 1, NC)]
            ax = ux[r, don]
            ay = uy[r, don]
            done = False
            if order == 3:
                for q in range(5):
                    c = clamp(don - 2 + q, NN)
                    wq[q] = mpre[w, c]
                    xa[q] = ux[r, c]
                    ya[q] = uy[r, c]
                if positive5(wq):
                    sig = fabs(nf) / mpre[w, don]
                    ax = ppm_face(xa, wq, sig, nf >= 0.0)
                    ay = ppm_face(ya, wq, sig, nf >= 0.0)
                    done = True
            if not done and order >= 2 and mpre[w, don] > 0.0:
                sig = fabs(nf) / mpre[w, don]
                if sig > 1.0: sig = 1.0
                wd = width[j]
                ax = ax + mom_limited(ux[r, up], ux[r, don], ux[r, dn], sig, wd, wdif)
                ay = ay + mom_limited(uy[r, up], uy[r, don], uy[r, dn], sig, wd, wdif)
            fux[w, j] = nf * ax
            fuy[w, j] = nf * ay
            fke[w, j] = 0.5 * (fux[w, j] * ax + fuy[w, j] * ay)


cdef void _mom_update(bint ke_fix, Py_ssize_t c0, Py_ssize_t c1, Py_ssize_t wo, Py_ssize_t j0,
                      Py_ssize_t j1, lines ux, lines uy, lines dk, lines nflux, lines mpre,
                      lines mpost, lines fux, lines fuy, lines fke) noexcept nogil:
    """Lines [c0, c1): the velocities of the nodes [j0, j1) (and their kinetic-energy defect)."""
    cdef bint along = lines is rows
    cdef Py_ssize_t a, b, r = 0, j = 0, w
    cdef Py_ssize_t outer = c1 - c0 if along else j1 - j0, inner = j1 - j0 if along else c1 - c0
    cdef double m, fl, fr, kpre, nx_, ny_, ox, oy
    for a in range(outer):
        for b in range(inner):
            walk(along, c0, a, b, &r, &j)
            j += j0
            w = r - c0 + wo
            m = mpost[w, j]
            if m <= 0.0:  # no mass around the node (void): no velocity
                ux[r, j] = 0.0
                uy[r, j] = 0.0
                if ke_fix:
                    dk[r, j] = 0.0
            elif m > 0.0:
                # u_new m_post = u m_pre + F_in - F_out with m_pre = m_post - f_in + f_out,
                # written as an increment: exact (no round-off) for a uniform velocity
                fl = nflux[w, j - 1]
                fr = nflux[w, j]
                ox = ux[r, j]
                oy = uy[r, j]
                nx_ = ox + (fux[w, j - 1] - ox * fl - fux[w, j] + ox * fr) / m
                ny_ = oy + (fuy[w, j - 1] - oy * fl - fuy[w, j] + oy * fr) / m
                if outflow_exceeds(fl, fr, mpre[w, j]):
                    nx_ = bounded(nx_, ox, fux[w, j - 1], fl, fux[w, j], fr)
                    ny_ = bounded(ny_, oy, fuy[w, j - 1], fl, fuy[w, j], fr)
                ux[r, j] = nx_
                uy[r, j] = ny_
                if ke_fix:
                    kpre = ox * ox + oy * oy
                    dk[r, j] = defect_bounded(0.5 * (kpre - nx_ * nx_ - ny_ * ny_) + (
                        fke[w, j - 1] - 0.5 * fl * kpre - fke[w, j] + 0.5 * fr * kpre) / m,
                        kpre, nx_ * nx_ + ny_ * ny_, fke[w, j - 1], fl, fke[w, j], fr)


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
