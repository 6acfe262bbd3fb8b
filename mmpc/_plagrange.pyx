# Marker particles in the Lagrangian stage (docs/method.md §2.2): the move with the node
# velocities (and the boxes' strain), formulas (1)-(3), the history variables, the remap's
# kinetic-energy return. Particles are a struct of arrays (mmpc.particles.ParticleStore).

from libc.math cimport exp, fabs, pow

from mmpc._inline cimport eos_p, floored
from mmpc._particles cimport ParticleArrays, ParticleWork


cpdef enum History:
    # the built-in history variables' update rules (mmpc.history.RULES), switched on in _update
    PEAK_PRESSURE = 0
    PEAK_DENSITY = 1
    BURN_FRACTION = 2
    PEAK_CELL_PRESSURE = 3
    ORIGIN_X = 4
    ORIGIN_Y = 5


ctypedef struct Burn:
    # burn_fraction's rate d lambda/dt = k (1 - lambda) (P / pref)^m (Particles.burn)
    double k
    double pref
    double m


# the momentum correction is skipped where the particles' momentum along an axis is below this
# share of |cell momentum| + |particles' momentum| (their momentum is then round-off of 0, and
# the ratio lambda would be noise)
cdef double MOMENTUM_ZERO = 1e-12


cdef inline Py_ssize_t _locate(double c, Py_ssize_t j, double[::1] nodes) noexcept nogil:
    """The cell holding coordinate c, starting from cell j (c is at most one cell away)."""
    if c < nodes[j] and j > 0:
        return j - 1
    if c > nodes[j + 1] and j + 2 < nodes.shape[0]:
        return j + 1
    return j


cdef inline double _unit(double s) noexcept nogil:
    """s held to [-1, 2]: a centre the sweeps left outside its cell (a whole particle moved
    over a face stays where it is) takes its cell's velocity field extended linearly, exact
    for a linear field, but never more than a cell beyond (an extrapolation that far would
    feed on itself: the particle would run away from its cell)."""
    return -1.0 if s < -1.0 else (2.0 if s > 2.0 else s)


cdef inline double _bilin(double[:, ::1] a0, double[:, ::1] a1, Py_ssize_t k, Py_ssize_t i,
                          double s, double t) noexcept nogil:
    """The time-centred (a0 + a1) / 2 of a node field, bilinear in cell (k, i) at (s, t)."""
    return 0.5 * ((1 - s) * (1 - t) * (a0[k, i] + a1[k, i])
                  + s * (1 - t) * (a0[k, i + 1] + a1[k, i + 1])
                  + (1 - s) * t * (a0[k + 1, i] + a1[k + 1, i])
                  + s * t * (a0[k + 1, i + 1] + a1[k + 1, i + 1]))


def move(double dt, ParticleArrays P, Py_ssize_t n, double[:, ::1] ux0, double[:, ::1] uy0,
         double[:, ::1] ux1, double[:, ::1] uy1, double[::1] xn, double[::1] yn,
         ParticleWork W, double lam_lo, double lam_hi, bint correct):
    """Lagrangian move (§2.2) of the particles and their boxes with the time-centred node
    velocity, bilinear in the cell: the midpoint rule (the velocity at the point half a step
    along the velocity at the start; second order, so a reversing flow brings the particles
    back: docs/decisions.md, "The move is the midpoint rule"). The box's widths follow the velocity
    gradient there along each axis (its ends move with the flow); sx, sy (out): their ratios
    this step (the first sweep of the remap uses the one across it).
    correct: the paper's per-cell momentum correction lambda = P_cell / P_particles (P_cell =
    mean corner velocity x particle mass), skipped (lambda = 1) where |P_particles| is ~0 or
    lambda is outside [lam_lo, lam_hi]; off by default (docs/decisions.md).
    Particles keep their cell (the sweeps move them between cells).
    Node velocities at n (ux0, uy0) and n+1 (ux1, uy1), nodes xn, yn; particles 0..n-1 of P;
    W: work (its upx, upy per particle, M, Px, Py per cell)."""
    cdef Py_ssize_t p, k, i, kk, ii
    cdef double s, t, m, pcx, pcy, lx, ly, ub, gx, gy, vx0, vy0, xx, yy
    W.reserve(P.cap)
    cdef double[::1] x = P.x, y = P.y, wx = P.wx, wy = P.wy, sx = P.sx, sy = P.sy
    cdef double[::1] vol = P.vol, rho = P.rho, upx = W.upx, upy = W.upy
    cdef int[::1] pk = P.pk, pi = P.pi
    cdef double[:, ::1] M = W.M, Px = W.Px, Py = W.Py
    with nogil:
        if correct:
            for p in range(n):
                M[pk[p], pi[p]] = 0.0
                Px[pk[p], pi[p]] = 0.0
                Py[pk[p], pi[p]] = 0.0
        for p in range(n):
            k = pk[p]
            i = pi[p]
            s = _unit((x[p] - xn[i]) / (xn[i + 1] - xn[i]))
            t = _unit((y[p] - yn[k]) / (yn[k + 1] - yn[k]))
            vx0 = _bilin(ux0, ux1, k, i, s, t)
            vy0 = _bilin(uy0, uy1, k, i, s, t)
            # the velocity and its gradient at the midpoint of the step's path (second order
            # in the step)
            xx = x[p] + 0.5 * dt * vx0
            yy = y[p] + 0.5 * dt * vy0
            ii = _locate(xx, i, xn)
            kk = _locate(yy, k, yn)
            s = _unit((xx - xn[ii]) / (xn[ii + 1] - xn[ii]))
            t = _unit((yy - yn[kk]) / (yn[kk + 1] - yn[kk]))
            upx[p] = _bilin(ux0, ux1, kk, ii, s, t)
            upy[p] = _bilin(uy0, uy1, kk, ii, s, t)
            gx = (_bilin(ux0, ux1, kk, ii, 1.0, t) - _bilin(ux0, ux1, kk, ii, 0.0, t)) \
                / (xn[ii + 1] - xn[ii])
            gy = (_bilin(uy0, uy1, kk, ii, s, 1.0) - _bilin(uy0, uy1, kk, ii, s, 0.0)) \
                / (yn[kk + 1] - yn[kk])
            sx[p] = 1.0 + dt * gx
            sy[p] = 1.0 + dt * gy
            if sx[p] < 0.0:
                sx[p] = 0.0
            if sy[p] < 0.0:
                sy[p] = 0.0
            wx[p] *= sx[p]
            wy[p] *= sy[p]
            if correct:
                m = rho[p] * vol[p]
                M[k, i] += m
                Px[k, i] += m * upx[p]
                Py[k, i] += m * upy[p]
        for p in range(n):
            k = pk[p]
            i = pi[p]
            lx = 1.0
            ly = 1.0
            if correct and M[k, i] > 0.0:
                pcx = 0.125 * (ux0[k, i] + ux1[k, i] + ux0[k, i + 1] + ux1[k, i + 1]
                               + ux0[k + 1, i] + ux1[k + 1, i] + ux0[k + 1, i + 1]
                               + ux1[k + 1, i + 1]) * M[k, i]
                pcy = 0.125 * (uy0[k, i] + uy1[k, i] + uy0[k, i + 1] + uy1[k, i + 1]
                               + uy0[k + 1, i] + uy1[k + 1, i] + uy0[k + 1, i + 1]
                               + uy1[k + 1, i + 1]) * M[k, i]
                ub = fabs(pcx) + fabs(Px[k, i])
                if fabs(Px[k, i]) > MOMENTUM_ZERO * ub and ub > 0.0:
                    lx = pcx / Px[k, i]
                    if lx < lam_lo or lx > lam_hi:
                        lx = 1.0
                ub = fabs(pcy) + fabs(Py[k, i])
                if fabs(Py[k, i]) > MOMENTUM_ZERO * ub and ub > 0.0:
                    ly = pcy / Py[k, i]
                    if ly < lam_lo or ly > lam_hi:
                        ly = 1.0
            x[p] += lx * upx[p] * dt
            y[p] += ly * upy[p] * dt


def thermo(ParticleArrays P, Py_ssize_t n, double[:, :, ::1] r_ratio, double[:, :, ::1] de,
           double[:, :, ::1] v_ratio, int[::1] floor):
    """Formulas (1)-(3): each particle follows its material's Lagrangian change in its cell:
    rho_p *= rho_m'/rho_m, e_p += e_m' - e_m, V_p *= V_m'/V_m (mass kept; energy sums match).
    Formula (2) is additive: a particle colder than its material's mean can be taken below
    e = 0 by an expansion; where floor[material] (ideal gases) it stops at 0. Returns the
    energy that added (mass x the part not taken). Particles 0..n-1 of P; the ratios and de
    per material and cell (nmat, NY, NX)."""
    cdef Py_ssize_t p
    cdef double d, added = 0.0
    cdef double[::1] rho = P.rho, e = P.e, vol = P.vol
    cdef int[::1] mat = P.mat, pk = P.pk, pi = P.pi
    with nogil:
        for p in range(n):
            rho[p] *= r_ratio[mat[p], pk[p], pi[p]]
            vol[p] *= v_ratio[mat[p], pk[p], pi[p]]
            d = de[mat[p], pk[p], pi[p]]
            if floor[mat[p]]:
                d = floored(e[p], d)
                added += rho[p] * vol[p] * (d - de[mat[p], pk[p], pi[p]])
            e[p] += d
    return added


def history(int[::1] codes, ParticleArrays P, Py_ssize_t n, double[:, ::1] eosp,
            double[:, ::1] pcell, double dt, Burn burn):
    """The Lagrangian update of the particles' history variables (codes: History, one per row
    of P.h; mmpc.history) from each particle's own state after the Lagrangian stage (pcell: the
    cell pressure; eosp: the materials' EOS parameters; burn: a dict k, pref, m)."""
    cdef Py_ssize_t v, p
    cdef double[:, ::1] ph = P.h
    cdef double[::1] rho = P.rho, e = P.e
    cdef int[::1] mat = P.mat, pk = P.pk, pi = P.pi
    with nogil:
        for v in range(codes.shape[0]):
            for p in range(n):
                _update(codes[v], &ph[v, p], rho[p], e[p], eosp[mat[p], 0], eosp[mat[p], 1],
                        eosp[mat[p], 2], eosp[mat[p], 3], pcell[pk[p], pi[p]], dt, burn)


def history_grid(int[::1] codes, double[:, :, :, ::1] hg, double[:, :, ::1] vf,
                 double[:, :, ::1] rho_m, double[:, :, ::1] e_m, double[:, ::1] eosp,
                 double[:, ::1] pcell, int[:, ::1] pband, int[::1] is_pmat, double dt, Burn burn,
                 int k0, int k1, int i0, int i1):
    """The same update for the grid copy, where a particle material is in grid form."""
    cdef Py_ssize_t v, m, kk, i
    with nogil:
        for v in range(codes.shape[0]):
            for m in range(vf.shape[0]):
                if not is_pmat[m]:
                    continue
                for kk in range(k0, k1):
                    for i in range(i0, i1):
                        if (pband[kk, i] >> m) & 1 or vf[m, kk, i] <= 0.0 \
                                or rho_m[m, kk, i] <= 0.0:
                            continue
                        _update(codes[v], &hg[v, m, kk, i], rho_m[m, kk, i], e_m[m, kk, i],
                                eosp[m, 0], eosp[m, 1], eosp[m, 2], eosp[m, 3], pcell[kk, i],
                                dt, burn)


cdef inline void _update(int code, double* h, double rho, double e, double gam, double rho0,
                         double c0, double nexp, double pc, double dt, Burn burn) noexcept nogil:
    cdef double pr
    if code == PEAK_PRESSURE:
        pr = eos_p(rho, e, gam, rho0, c0, nexp)
        if pr > h[0]:
            h[0] = pr
    elif code == PEAK_DENSITY:
        if rho > h[0]:
            h[0] = rho
    elif code == BURN_FRACTION:
        # d lambda/dt = k (1 - lambda) (P / P_ref)^m, exact for P held over the step
        pr = eos_p(rho, e, gam, rho0, c0, nexp)
        if pr > 0.0 and burn.k > 0.0:
            h[0] = 1.0 - (1.0 - h[0]) * exp(-burn.k * pow(pr / burn.pref, burn.m) * dt)
    elif code == PEAK_CELL_PRESSURE:
        if pc > h[0]:
            h[0] = pc
    # ORIGIN_X, ORIGIN_Y: labels, unchanged


def ke_to_particles(double[:, ::1] dk, ParticleArrays P, Py_ssize_t n, int[::1] floor):
    """The remap's kinetic-energy defect (see _remap.ke_to_cells) to the particles: each gets
    its cell's share per unit mass, as the cell's materials do (so §8 keeps it); where
    floor[material] none is taken below e = 0. Returns the energy the floor added."""
    cdef Py_ssize_t p, k, i
    cdef double de, dp, added = 0.0
    cdef double[::1] rho = P.rho, e = P.e, vol = P.vol
    cdef int[::1] mat = P.mat, pk = P.pk, pi = P.pi
    with nogil:
        for p in range(n):
            k = pk[p]
            i = pi[p]
            de = 0.25 * (dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1])
            dp = floored(e[p], de) if floor[mat[p]] else de
            added += rho[p] * vol[p] * (dp - de)
            e[p] += dp
    return added
