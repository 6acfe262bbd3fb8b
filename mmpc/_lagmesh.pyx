# Kernels of the pure Lagrangian step on a moving, logically rectangular quadrilateral mesh
# (Effects(remap=False)): the staggered scheme of the paper's §2.1 without the remap. Node
# coordinates X, Y and velocities ux, uy (ny+1, nx+1), cell fields (ny, nx), no ghost layers
# (boundary conditions act on the boundary nodes). Cell corners counter-clockwise:
# (k, i), (k, i+1), (k+1, i+1), (k+1, i).
#
# Corner forces are f_ca = (p + q) dA_c/dx_a with A_c the planar area (a quadratic of the
# coordinates); in r-z the momentum is area-weighted (Wilkins), as in the fixed-grid step, and
# the volume per radian is V = A * (the centroid's r).

from libc.math cimport fabs, sqrt

from mmpc._inline cimport eos_c2, eos_p
from mmpc._lagrange cimport DT_DIVERGENCE, DT_SOUND, DtControl, DtParams

# added to c^2 + 2 q / rho under the square root of the Courant limit, so that a cell at rest
# with no sound speed (c = q = 0) gives a huge dt rather than a division by zero
cdef double C2_FLOOR = 1e-300


cdef inline void corners(double[:, ::1] X, double[:, ::1] Y, Py_ssize_t k, Py_ssize_t i,
                         double* x, double* y) noexcept nogil:
    x[0] = X[k, i]; y[0] = Y[k, i]
    x[1] = X[k, i + 1]; y[1] = Y[k, i + 1]
    x[2] = X[k + 1, i + 1]; y[2] = Y[k + 1, i + 1]
    x[3] = X[k + 1, i]; y[3] = Y[k + 1, i]


cdef inline double area(double* x, double* y) noexcept nogil:
    return 0.5 * ((x[0] - x[2]) * (y[1] - y[3]) - (x[1] - x[3]) * (y[0] - y[2]))


cdef inline double rvolume(double* x, double* y) noexcept nogil:
    """Volume per radian of the quadrilateral turned about y = 0: the integral of y dA,
    summed over the edges (exact for straight edges)."""
    cdef double s = 0.0
    cdef int a, b
    for a in range(4):
        b = (a + 1) % 4
        s += (x[a] * y[b] - x[b] * y[a]) * (y[a] + y[b])
    return s / 6.0


def geometry(double[:, ::1] X, double[:, ::1] Y, double[:, ::1] A, double[:, ::1] V, bint rz):
    """Planar areas A and volumes V (= A planar; per radian in r-z)."""
    cdef Py_ssize_t k, i, ny = A.shape[0], nx = A.shape[1]
    cdef double x[4]
    cdef double y[4]
    with nogil:
        for k in range(ny):
            for i in range(nx):
                corners(X, Y, k, i, x, y)
                A[k, i] = area(x, y)
                V[k, i] = rvolume(x, y) if rz else A[k, i]


def eos_visc_dt(double[:, ::1] rho, double[:, ::1] e, int[:, ::1] mat, double[:, ::1] eosp,
                double[:, ::1] X, double[:, ::1] Y, double[:, ::1] ux, double[:, ::1] uy,
                double[:, ::1] A, double[:, ::1] p, double[:, ::1] cs, double[:, ::1] q,
                DtParams prm):
    """Pressure, sound speed, viscosity (compression only: q = rho (q_quad (L div)^2 + q_lin c
    L |div|) with div = (dA/dt) / A and L = sqrt(A)) and the stable time step: cfl L / sqrt(c^2
    + 2 q / rho), and no cell's area changing by more than dvol_max in a step (prm: a dict of
    _lagrange.DtParams). Returns (dt, control, k, i): the limiting cell and which limit it was
    (DT_SOUND, DT_DIVERGENCE)."""
    cdef Py_ssize_t k, i, a, b, d, ny = rho.shape[0], nx = rho.shape[1], mk = 0, mi = 0
    cdef double x[4]
    cdef double y[4]
    cdef double u[4]
    cdef double v[4]
    cdef double dAdt, div, L, c2, dt = 1e300, dtc
    cdef double qquad = prm.q_quad, qlin = prm.q_lin, cfl = prm.cfl, dvol_max = prm.dvol_max
    cdef bint visc = prm.viscosity
    cdef DtControl control = DT_SOUND, ctl
    with nogil:
        for k in range(ny):
            for i in range(nx):
                p[k, i] = eos_p(rho[k, i], e[k, i], eosp[mat[k, i], 0], eosp[mat[k, i], 1],
                                eosp[mat[k, i], 2], eosp[mat[k, i], 3])
                c2 = eos_c2(rho[k, i], e[k, i], p[k, i], eosp[mat[k, i], 0], eosp[mat[k, i], 1],
                            eosp[mat[k, i], 2], eosp[mat[k, i], 3])
                cs[k, i] = sqrt(c2)
                corners(X, Y, k, i, x, y)
                corners(ux, uy, k, i, u, v)
                dAdt = 0.0
                for a in range(4):
                    b = (a + 1) % 4
                    d = (a + 3) % 4
                    dAdt += 0.5 * (u[a] * (y[b] - y[d]) - v[a] * (x[b] - x[d]))
                div = dAdt / A[k, i]
                L = sqrt(fabs(A[k, i]))
                q[k, i] = 0.0
                if visc and div < 0.0:
                    q[k, i] = rho[k, i] * (qquad * (L * div) ** 2 + qlin * cs[k, i] * L * fabs(div))
                dtc = cfl * L / sqrt(c2 + 2.0 * q[k, i] / rho[k, i] + C2_FLOOR)
                ctl = DT_SOUND
                if dAdt != 0.0 and dvol_max * fabs(A[k, i] / dAdt) < dtc:
                    dtc = dvol_max * fabs(A[k, i] / dAdt)
                    ctl = DT_DIVERGENCE
                if dtc < dt:
                    dt = dtc
                    mk = k
                    mi = i
                    control = ctl
    return dt, control, mk, mi


cdef inline void hourglass(double[:, ::1] ux, double[:, ::1] uy, Py_ssize_t k, Py_ssize_t i,
                           double w, double* hx, double* hy) noexcept nogil:
    """The viscous force of the cell's hourglass mode on each corner: -w (G . u) G / 4 with
    G = (1, -1, 1, -1) over the corners (the mode the corner forces of one pressure cannot
    see); w = kappa rho c sqrt(A)."""
    cdef double gx = ux[k, i] - ux[k, i + 1] + ux[k + 1, i + 1] - ux[k + 1, i]
    cdef double gy = uy[k, i] - uy[k, i + 1] + uy[k + 1, i + 1] - uy[k + 1, i]
    hx[0] = -0.25 * w * gx
    hy[0] = -0.25 * w * gy


def corner_forces(double[:, ::1] X, double[:, ::1] Y, double[:, ::1] p, double[:, ::1] q,
                  double[:, ::1] Fx, double[:, ::1] Fy, double[:, ::1] hw, double[:, ::1] ux,
                  double[:, ::1] uy):
    """Node forces F_a = sum over the cells c around a of (p_c + q_c) dA_c/dx_a, plus the
    hourglass viscosity (weights hw per cell, on velocities ux, uy; hw = 0: none)."""
    cdef Py_ssize_t k, i, a, b, d, ny = p.shape[0], nx = p.shape[1]
    cdef int kk[4]
    cdef int ii[4]
    cdef double x[4]
    cdef double y[4]
    cdef double s, g, hx = 0.0, hy = 0.0  # hx, hy: hourglass() sets them
    with nogil:
        Fx[:, :] = 0.0
        Fy[:, :] = 0.0
        for k in range(ny):
            for i in range(nx):
                corners(X, Y, k, i, x, y)
                kk[0] = k; ii[0] = i
                kk[1] = k; ii[1] = i + 1
                kk[2] = k + 1; ii[2] = i + 1
                kk[3] = k + 1; ii[3] = i
                s = 0.5 * (p[k, i] + q[k, i])
                hourglass(ux, uy, k, i, hw[k, i], &hx, &hy)
                for a in range(4):
                    b = (a + 1) % 4
                    d = (a + 3) % 4
                    g = 1.0 if a % 2 == 0 else -1.0
                    Fx[kk[a], ii[a]] += s * (y[b] - y[d]) + g * hx
                    Fy[kk[a], ii[a]] -= s * (x[b] - x[d]) - g * hy


def node_mass(double[:, ::1] rho, double[:, ::1] A, double[:, ::1] M):
    """Node masses: a quarter of the planar mass rho A of each cell around (area-weighted in
    r-z, as the forces)."""
    cdef Py_ssize_t k, i, ny = rho.shape[0], nx = rho.shape[1]
    cdef double m
    with nogil:
        M[:, :] = 0.0
        for k in range(ny):
            for i in range(nx):
                m = 0.25 * rho[k, i] * A[k, i]
                M[k, i] += m
                M[k, i + 1] += m
                M[k + 1, i + 1] += m
                M[k + 1, i] += m


def compatible_energy(double dt, double[:, ::1] X, double[:, ::1] Y, double[:, ::1] p,
                      double[:, ::1] q, double[:, ::1] ux0, double[:, ::1] uy0,
                      double[:, ::1] ux1, double[:, ::1] uy1, double[:, ::1] mass,
                      double[:, ::1] e, double[:, ::1] hw):
    """Planar: e_c -= dt sum_a f_ca . (u_a^n + u_a^n+1) / 2 / m_c with the corner forces of
    corner_forces on the same (X, Y, p, q): the work the nodes receive is exactly what the
    cells give, so total energy is conserved to round-off."""
    cdef Py_ssize_t k, i, a, b, d, ny = p.shape[0], nx = p.shape[1]
    cdef double x[4]
    cdef double y[4]
    cdef double u0[4]
    cdef double v0[4]
    cdef double u1[4]
    cdef double v1[4]
    cdef double s, w, g, hx = 0.0, hy = 0.0  # hx, hy: hourglass() sets them
    with nogil:
        for k in range(ny):
            for i in range(nx):
                corners(X, Y, k, i, x, y)
                corners(ux0, uy0, k, i, u0, v0)
                corners(ux1, uy1, k, i, u1, v1)
                s = 0.5 * (p[k, i] + q[k, i])
                hourglass(ux0, uy0, k, i, hw[k, i], &hx, &hy)
                w = 0.0
                for a in range(4):
                    b = (a + 1) % 4
                    d = (a + 3) % 4
                    g = 1.0 if a % 2 == 0 else -1.0
                    w += (s * (y[b] - y[d]) + g * hx) * 0.5 * (u0[a] + u1[a]) \
                        + (-s * (x[b] - x[d]) + g * hy) * 0.5 * (v0[a] + v1[a])
                e[k, i] -= dt * w / mass[k, i]
