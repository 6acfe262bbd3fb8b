# Lagrangian-stage kernels of the staggered grid (the paper's §2.1).
#
# Layout (every kernel): C-ordered arrays indexed [k, i] (y row, x column), with G ghost layers.
#   cells  (NY, NX)          NY = ny + 2G, NX = nx + 2G; interior k in [G, G+ny), i in [G, G+nx)
#   nodes  (NY+1, NX+1)      node (k, i) is the lower-left corner of cell (k, i)
#   x-faces (NY, NX+1)       face (k, i) is the left face of cell (k, i)
#   y-faces (NY+1, NX)       face (k, i) is the bottom face of cell (k, i)
# Geometry of the fixed rectilinear grid, as 1D factors:
#   dxc[i], dyc[k]  cell widths;  rc[k] mean radius |y| of cell row k (1 in planar);
#   ry[k]  |y| of node row k (1 in planar).
#   cell volume V = dxc[i] dyc[k] rc[k]; x-face area dyc[k] rc[k]; y-face area dxc[i] ry[k];
#   in r-z these are per radian. Momentum is area-weighted (Wilkins): node forces and node masses
#   use the planar cell area dxc dyc, so a pressure gradient accelerates as in planar geometry.
#   The factors are a GridAxes; a material's EOS parameters eos = (gamma, rho0, c0, n), a row
#   of the multi-material kernels' eosp.
# Kernels take explicit index ranges [k0, k1) x [i0, i1) and allocate nothing. Each cuts its rows
# into a block per thread (blocks, cut) run on as many OpenMP threads: a cell's or node's
# update reads only fields the kernel does not write, so the result does not depend on the
# blocks; eos_visc_dt takes each block's first smallest limit and of those the first smallest,
# as one scan would.

from cython.parallel cimport prange
from libc.math cimport sqrt, fabs

from mmpc._inline cimport blocks, cut, eos_c2, eos_p

cdef enum:
    MAX_BLOCKS = 256  # the most blocks of rows (solver.MAX_THREADS)

# DtControl's names (Solver.dt_control)
DT_CONTROL_NAMES = {DT_SOUND: "sound", DT_VELOCITY: "velocity", DT_DIVERGENCE: "divergence"}


cdef class GridAxes:
    """The fixed grid's 1-D factors dxc (columns), dyc, rc (rows), ry (node rows)."""

    def __init__(self, double[::1] dxc, double[::1] dyc, double[::1] rc, double[::1] ry):
        self.dxc = dxc
        self.dyc = dyc
        self.rc = rc
        self.ry = ry


cdef inline double corner_max(double[:, ::1] u, Py_ssize_t k, Py_ssize_t i) noexcept nogil:
    """The largest |u| over the four nodes of cell (k, i)."""
    cdef double m = fabs(u[k, i]), t
    t = fabs(u[k, i + 1])
    if t > m: m = t
    t = fabs(u[k + 1, i])
    if t > m: m = t
    t = fabs(u[k + 1, i + 1])
    if t > m: m = t
    return m


cdef inline bint surely_not_below(double a, double b, double dt) noexcept nogil:
    """A limit whose division can be left out: the quotient a / b (a > 0, b >= 0), and for
    the volume-change limit dvol_max / (dvn / vol) with a = dvol_max vol, b = |dvn|, as its
    divisions round it, is surely not below dt: a exceeds dt b by more than the few roundings
    of the products and quotients (1e-12 is some 4500 units in the last place), so the scan's
    strict < would fail and its result is the one every quotient makes. b = 0 (no volume
    change) is left out, as the scan leaves it out. Uncertain (or an overflow, a NaN):
    False, and the division is made."""
    return a >= (dt * b) * (1.0 + 1e-12)


def not_below(double a, double b, double dt):
    """surely_not_below (for tests/test_dt_control.py)."""
    return surely_not_below(a, b, dt)


ctypedef struct DtMin:
    # a block of rows' first smallest time-step limit, its cell and which limit it was
    double dt
    Py_ssize_t k, i
    DtControl control


def eos_visc_dt(double[:, ::1] rho, double[:, ::1] e, double[:, ::1] p, double[:, ::1] cs,
                double[:, ::1] q, double[:, ::1] ux, double[:, ::1] uy, GridAxes axes,
                double[::1] eos, DtParams prm, int k0, int k1, int i0, int i1,
                bint do_eos=True, int threads=1):
    """One pass over cells at time n: pressure, sound speed, viscosity, time-step limit.

    rho, e (cells, n) -> p, cs, q (cells, n).  ux, uy (nodes, n). prm: a dict of DtParams.
    Viscosity acts in compression only: q = rho (q_quad J^2 + q_lin c |J|), J = L div < 0 the
    velocity jump across the cell, L the cell width along the compression.
    do_eos false: p and cs are given (the multi-material EOS filled them) and kept.
    Returns (dt, control, k, i): dt = min over cells of
    cfl * min(dx / (c_eff + |u_x|), dy / (c_eff + |u_y|)) and dvol_max / |dV/V per unit time|;
    the limiting cell (k, i) and which limit it was (DtControl: a Courant limit whose c_eff is
    at least the flow speed is DT_SOUND, else DT_VELOCITY; the volume change DT_DIVERGENCE).
    """
    cdef DtMin res[MAX_BLOCKS]
    cdef DtMin best
    cdef Py_ssize_t t, nb = blocks(threads if threads < MAX_BLOCKS else MAX_BLOCKS, k0, k1)
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc, rc = axes.rc, ry = axes.ry
    with nogil:
        if nb <= 1:
            _eos_visc_dt(rho, e, p, cs, q, ux, uy, dxc, dyc, rc, ry, eos, prm, k0, k1, i0, i1,
                         do_eos, &res[0])
        else:
            for t in prange(nb, num_threads=nb, schedule="static"):
                _eos_visc_dt(rho, e, p, cs, q, ux, uy, dxc, dyc, rc, ry, eos, prm,
                             cut(k0, k1, t, nb), cut(k0, k1, t + 1, nb), i0, i1, do_eos, &res[t])
    best = res[0]
    for t in range(1, nb):
        if res[t].dt < best.dt:  # strictly: the first of equal limits, as one scan
            best = res[t]
    return best.dt, best.control, best.k, best.i


cdef void _eos_visc_dt(double[:, ::1] rho, double[:, ::1] e, double[:, ::1] p,
                       double[:, ::1] cs, double[:, ::1] q, double[:, ::1] ux, double[:, ::1] uy,
                       double[::1] dxc, double[::1] dyc, double[::1] rc, double[::1] ry,
                       double[::1] eos, DtParams prm, Py_ssize_t k0, Py_ssize_t k1,
                       Py_ssize_t i0, Py_ssize_t i1, bint do_eos, DtMin* out) noexcept nogil:
    """eos_visc_dt on the rows [k0, k1): out = the first smallest limit in the scan."""
    cdef Py_ssize_t k, i
    cdef double dt = 1e300, dtc, du, dv, div, dvt, J, L, r, c2, ceff, uxm, uym
    cdef double dx, dy, vol, dvn
    cdef double gam = eos[0], rho0 = eos[1], c0 = eos[2], nexp = eos[3]
    cdef double cq = prm.q_quad, cl = prm.q_lin, cfl = prm.cfl, dvmax = prm.dvol_max
    cdef bint do_visc = prm.viscosity
    cdef Py_ssize_t kmin = -1, imin = -1
    cdef DtControl control = DT_SOUND
    for k in range(k0, k1):
        dy = dyc[k]
        for i in range(i0, i1):
            dx = dxc[i]
            r = rho[k, i]
            if do_eos:
                p[k, i] = eos_p(r, e[k, i], gam, rho0, c0, nexp)
                c2 = eos_c2(r, e[k, i], p[k, i], gam, rho0, c0, nexp)
                cs[k, i] = sqrt(c2)
            else:
                c2 = cs[k, i] * cs[k, i]
            du = 0.5 * (ux[k, i + 1] + ux[k + 1, i + 1] - ux[k, i] - ux[k + 1, i])
            dv = 0.5 * (uy[k + 1, i] + uy[k + 1, i + 1] - uy[k, i] - uy[k, i + 1])
            div = du / dx + dv / dy
            if do_visc and div < 0.0:
                if fabs(du) + fabs(dv) > 0.0:
                    L = (fabs(du) * dx + fabs(dv) * dy) / (fabs(du) + fabs(dv))
                else:
                    L = dx if dx < dy else dy
                J = L * div
                q[k, i] = r * (cq * J * J - cl * cs[k, i] * J)
            else:
                q[k, i] = 0.0
            ceff = sqrt(c2 + 2.0 * q[k, i] / r) if r > 0.0 else 0.0
            uxm = corner_max(ux, k, i)
            uym = corner_max(uy, k, i)
            # each limit's division only where it may be below dt (surely_not_below)
            if ceff + uxm > 0.0 and not surely_not_below(cfl * dx, ceff + uxm, dt):
                dtc = cfl * dx / (ceff + uxm)
                if dtc < dt:
                    dt = dtc; kmin = k; imin = i
                    control = DT_SOUND if ceff >= uxm else DT_VELOCITY
            if ceff + uym > 0.0 and not surely_not_below(cfl * dy, ceff + uym, dt):
                dtc = cfl * dy / (ceff + uym)
                if dtc < dt:
                    dt = dtc; kmin = k; imin = i
                    control = DT_SOUND if ceff >= uym else DT_VELOCITY
            # true relative volume change rate (includes the r-z hoop term)
            vol = dx * dy * rc[k]
            dvn = (0.5 * dy * rc[k] * (ux[k, i + 1] + ux[k + 1, i + 1] - ux[k, i] - ux[k + 1, i])
                   + 0.5 * dx * (ry[k + 1] * (uy[k + 1, i] + uy[k + 1, i + 1])
                                 - ry[k] * (uy[k, i] + uy[k, i + 1])))
            if surely_not_below(dvmax * vol, fabs(dvn), dt):
                continue
            dvt = dvn / vol
            if dvt != 0.0:
                dtc = dvmax / fabs(dvt)
                if dtc < dt:
                    dt = dtc; kmin = k; imin = i
                    control = DT_DIVERGENCE
    out.dt = dt
    out.k = kmin
    out.i = imin
    out.control = control


def face_fluxes(double dt, double[:, ::1] ux0, double[:, ::1] uy0,
                double[:, ::1] ux1, double[:, ::1] uy1, GridAxes axes,
                double[:, ::1] vfx, double[:, ::1] vfy, int threads=1):
    """Face volume fluxes over the step (the paper's §3), on every face of the arrays.

    vfx (x-faces): dt * area * mean of the face's two node velocities at n and n+1 (CloverLeaf
    flux_calc); vfy likewise. Positive = towards +x / +y.
    """
    cdef Py_ssize_t t, NY = vfx.shape[0], nb = blocks(threads, 0, NY + 1)
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc, rc = axes.rc, ry = axes.ry
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _face_fluxes(dt, ux0, uy0, ux1, uy1, dxc, dyc, rc, ry, vfx, vfy,
                         cut(0, NY + 1, t, nb), cut(0, NY + 1, t + 1, nb))


cdef void _face_fluxes(double dt, double[:, ::1] ux0, double[:, ::1] uy0, double[:, ::1] ux1,
                       double[:, ::1] uy1, double[::1] dxc, double[::1] dyc, double[::1] rc,
                       double[::1] ry, double[:, ::1] vfx, double[:, ::1] vfy, Py_ssize_t k0,
                       Py_ssize_t k1) noexcept nogil:
    """face_fluxes on the face rows [k0, k1) (x-faces below row NY only)."""
    cdef Py_ssize_t k, i, NY = vfx.shape[0], NX = vfy.shape[1]
    cdef double a
    for k in range(k0, k1):
        if k < NY:
            a = 0.25 * dt * dyc[k] * rc[k]
            for i in range(NX + 1):
                vfx[k, i] = a * (ux0[k, i] + ux0[k + 1, i] + ux1[k, i] + ux1[k + 1, i])
        a = 0.25 * dt * ry[k]
        for i in range(NX):
            vfy[k, i] = a * dxc[i] * (uy0[k, i] + uy0[k, i + 1] + uy1[k, i] + uy1[k, i + 1])


def pdv_predict(double dt, double[:, ::1] rho0, double[:, ::1] e0, double[:, ::1] p,
                double[:, ::1] q, double[:, ::1] ux0, double[:, ::1] uy0, GridAxes axes,
                double[::1] eos, int k0, int k1, int i0, int i1, int threads=1):
    """PdV predictor: half-step volume change with the velocities at n; p(n) -> p(n+1/2) in place.

    e1 = e0 - (p + q) dV / m,  rho1 = rho0 V / (V + dV);  p <- EOS(rho1, e1).
    """
    cdef Py_ssize_t t, nb = blocks(threads, k0, k1)
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc, rc = axes.rc, ry = axes.ry
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _pdv_predict(dt, rho0, e0, p, q, ux0, uy0, dxc, dyc, rc, ry, eos,
                         cut(k0, k1, t, nb), cut(k0, k1, t + 1, nb), i0, i1)


cdef void _pdv_predict(double dt, double[:, ::1] rho0, double[:, ::1] e0, double[:, ::1] p,
                       double[:, ::1] q, double[:, ::1] ux0, double[:, ::1] uy0, double[::1] dxc,
                       double[::1] dyc, double[::1] rc, double[::1] ry, double[::1] eos,
                       Py_ssize_t k0, Py_ssize_t k1, Py_ssize_t i0,
                       Py_ssize_t i1) noexcept nogil:
    """pdv_predict on the rows [k0, k1)."""
    cdef Py_ssize_t k, i
    cdef double hdt = 0.25 * dt * 0.5, dV, vol, r1, e1
    cdef double gam = eos[0], rhoref = eos[1], c0 = eos[2], nexp = eos[3]
    for k in range(k0, k1):
        for i in range(i0, i1):
            vol = dxc[i] * dyc[k] * rc[k]
            dV = hdt * (dyc[k] * rc[k] * (ux0[k, i + 1] + ux0[k + 1, i + 1]
                                          - ux0[k, i] - ux0[k + 1, i])
                        + dxc[i] * (ry[k + 1] * (uy0[k + 1, i] + uy0[k + 1, i + 1])
                                    - ry[k] * (uy0[k, i] + uy0[k, i + 1]))) * 2.0
            if rho0[k, i] > 0.0:
                e1 = e0[k, i] - (p[k, i] + q[k, i]) * dV / (rho0[k, i] * vol)
                r1 = rho0[k, i] * vol / (vol + dV)
                p[k, i] = eos_p(r1, e1, gam, rhoref, c0, nexp)


def pdv_correct(double[:, ::1] rho0, double[:, ::1] e0, double[:, ::1] p, double[:, ::1] q,
                double[:, ::1] vfx, double[:, ::1] vfy, GridAxes axes,
                double[:, ::1] rho1, double[:, ::1] e1, int k0, int k1, int i0, int i1,
                int threads=1):
    """PdV corrector: the full step with the face fluxes (time-centred velocities) and p(n+1/2).

    rho0, e0 (n) -> rho1, e1 (n+1/2, the Lagrangian state) on the range; the same fluxes the
    remap uses, so the remap returns each cell exactly to its Eulerian volume.
    """
    cdef Py_ssize_t t, nb = blocks(threads, k0, k1)
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc, rc = axes.rc
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _pdv_correct(rho0, e0, p, q, vfx, vfy, dxc, dyc, rc, rho1, e1,
                         cut(k0, k1, t, nb), cut(k0, k1, t + 1, nb), i0, i1)


cdef void _pdv_correct(double[:, ::1] rho0, double[:, ::1] e0, double[:, ::1] p,
                       double[:, ::1] q, double[:, ::1] vfx, double[:, ::1] vfy, double[::1] dxc,
                       double[::1] dyc, double[::1] rc, double[:, ::1] rho1, double[:, ::1] e1,
                       Py_ssize_t k0, Py_ssize_t k1, Py_ssize_t i0,
                       Py_ssize_t i1) noexcept nogil:
    """pdv_correct on the rows [k0, k1)."""
    cdef Py_ssize_t k, i
    cdef double dV, vol
    for k in range(k0, k1):
        for i in range(i0, i1):
            vol = dxc[i] * dyc[k] * rc[k]
            dV = vfx[k, i + 1] - vfx[k, i] + vfy[k + 1, i] - vfy[k, i]
            if dV == 0.0:  # no volume change, no work: the state stays, bit for bit
                if &rho1[0, 0] != &rho0[0, 0]:
                    rho1[k, i] = rho0[k, i]
                    e1[k, i] = e0[k, i]
            elif rho0[k, i] > 0.0:
                e1[k, i] = e0[k, i] - (p[k, i] + q[k, i]) * dV / (rho0[k, i] * vol)
                rho1[k, i] = rho0[k, i] * vol / (vol + dV)
            else:
                e1[k, i] = e0[k, i]
                rho1[k, i] = 0.0


def accelerate(double dt, double[:, ::1] rho0, double[:, ::1] p, double[:, ::1] q,
               double[:, ::1] ux0, double[:, ::1] uy0, double[:, ::1] ux1, double[:, ::1] uy1,
               GridAxes axes, int k0, int k1, int i0, int i1, int threads=1):
    """Node acceleration from p(n+1/2) + q of the four cells around each node (area-weighted).

    Node range [k0, k1) x [i0, i1) (nodes); the cells around node (k, i) are (k-1..k, i-1..i).
    u1 = u0 - dt / m_node * (planar face length * pressure difference), m_node = 1/4 sum rho A.
    """
    cdef Py_ssize_t t, nb = blocks(threads, k0, k1)
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc
    with nogil:
        for t in prange(nb, num_threads=nb, schedule="static"):
            _accelerate(dt, rho0, p, q, ux0, uy0, ux1, uy1, dxc, dyc,
                        cut(k0, k1, t, nb), cut(k0, k1, t + 1, nb), i0, i1)


cdef void _accelerate(double dt, double[:, ::1] rho0, double[:, ::1] p, double[:, ::1] q,
                      double[:, ::1] ux0, double[:, ::1] uy0, double[:, ::1] ux1,
                      double[:, ::1] uy1, double[::1] dxc, double[::1] dyc, Py_ssize_t k0,
                      Py_ssize_t k1, Py_ssize_t i0, Py_ssize_t i1) noexcept nogil:
    """accelerate on the node rows [k0, k1)."""
    cdef Py_ssize_t k, i
    cdef double m, s, fx, fy
    for k in range(k0, k1):
        for i in range(i0, i1):
            m = 0.25 * (rho0[k - 1, i - 1] * dxc[i - 1] * dyc[k - 1]
                        + rho0[k - 1, i] * dxc[i] * dyc[k - 1]
                        + rho0[k, i - 1] * dxc[i - 1] * dyc[k]
                        + rho0[k, i] * dxc[i] * dyc[k])
            if m <= 0.0:  # only void around the node: no velocity
                ux1[k, i] = 0.0
                uy1[k, i] = 0.0
                continue
            s = 0.5 * dt / m
            fx = (dyc[k] * (p[k, i] + q[k, i] - p[k, i - 1] - q[k, i - 1])
                  + dyc[k - 1] * (p[k - 1, i] + q[k - 1, i] - p[k - 1, i - 1] - q[k - 1, i - 1]))
            fy = (dxc[i] * (p[k, i] + q[k, i] - p[k - 1, i] - q[k - 1, i])
                  + dxc[i - 1] * (p[k, i - 1] + q[k, i - 1] - p[k - 1, i - 1] - q[k - 1, i - 1]))
            ux1[k, i] = ux0[k, i] - s * fx
            uy1[k, i] = uy0[k, i] - s * fy
