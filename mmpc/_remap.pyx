# Eulerian-stage kernels: directional remap of cells and nodes back to the fixed grid (§3).
#
# Layout and geometry factors as in _lagrange.pyx. One sweep = cell advection (mass, energy)
# in one direction, a halo update, then momentum advection on the dual grid in the same
# direction. `first` says whether this is the first sweep of the step: the pre-sweep (Lagrangian)
# volume of a cell is V + div(flux) over both directions in the first sweep and over the sweep's
# own direction in the second (CloverLeaf advec_cell).
#
# order == 1: donor cell; order == 2: donor cell plus the van Leer-type limited correction of
# CloverLeaf (the paper's §2.1a), with Courant number sigma of volume (density) or mass (energy);
# order == 3: PPM (Colella & Woodward 1984; docs/method.md, "PPM remap"): the donor's monotonised
# parabola in the sweep's volume (density) or mass (energy, velocity) coordinate, averaged over
# the part that crosses the face; where a stencil width is not positive, order 2.
# Stencil indices outside the arrays are clamped (they only ever touch ghost values).

from libc.math cimport fabs

from mmpc._inline cimport clamp, floored, limited, positive5, ppm_face

def advect_cells_x(bint first, int order, double[:, ::1] rho, double[:, ::1] e,
                   double[:, ::1] vfx, double[:, ::1] vfy, double[:, ::1] mfx,
                   double[:, ::1] efx, double[::1] dxc, double[::1] dyc, double[::1] rc,
                   int k0, int k1):
    """x sweep of cell mass and energy on rows [k0, k1), all columns.

    rho, e: cells, updated in place (Lagrangian -> remapped in x).
    vfx, vfy: face volume fluxes of the step.  mfx, efx: x-face mass and energy fluxes (out).
    """
    cdef Py_ssize_t k, i, NX = rho.shape[1], don, up, dn, dif, q, c
    cdef double f, pv, sig, lim, wr, m_pre, m_post, v_post, dvy
    cdef double ra[5]
    cdef double ea[5]
    cdef double wv[5]
    cdef double wm[5]
    with nogil:
        for k in range(k0, k1):
            for i in range(NX + 1):
                f = vfx[k, i]
                if f > 0.0:
                    don = clamp(i - 1, NX); up = clamp(i - 2, NX); dn = clamp(i, NX); dif = don
                else:
                    don = clamp(i, NX); up = clamp(i + 1, NX); dn = clamp(i - 1, NX); dif = up
                if order == 1 or rho[k, don] <= 0.0:
                    mfx[k, i] = f * rho[k, don]
                    efx[k, i] = mfx[k, i] * e[k, don]
                    continue
                if order == 3:
                    for q in range(5):
                        c = clamp(don - 2 + q, NX)
                        ra[q] = rho[k, c]
                        ea[q] = e[k, c]
                        wv[q] = dxc[c] * dyc[k] * rc[k] + vfx[k, c + 1] - vfx[k, c]
                        if first:
                            wv[q] = wv[q] + vfy[k + 1, c] - vfy[k, c]
                        wm[q] = ra[q] * wv[q]
                    if positive5(wv) and positive5(wm):
                        mfx[k, i] = f * ppm_face(ra, wv, fabs(f) / wv[2], f > 0.0)
                        efx[k, i] = mfx[k, i] * ppm_face(ea, wm, fabs(mfx[k, i]) / wm[2], f > 0.0)
                        continue
                pv = dxc[don] * dyc[k] * rc[k] + vfx[k, don + 1] - vfx[k, don]
                if first:
                    pv = pv + vfy[k + 1, don] - vfy[k, don]
                sig = fabs(f) / pv
                wr = dxc[don] / dxc[dif]
                lim = limited(rho[k, up], rho[k, don], rho[k, dn], sig, wr)
                mfx[k, i] = f * (rho[k, don] + lim)
                sig = fabs(mfx[k, i]) / (rho[k, don] * pv)
                lim = limited(e[k, up], e[k, don], e[k, dn], sig, wr)
                efx[k, i] = mfx[k, i] * (e[k, don] + lim)
            for i in range(NX):
                dvy = vfy[k + 1, i] - vfy[k, i] if first else 0.0
                pv = dxc[i] * dyc[k] * rc[k] + vfx[k, i + 1] - vfx[k, i] + dvy
                v_post = pv + vfx[k, i] - vfx[k, i + 1]
                m_pre = rho[k, i] * pv
                m_post = m_pre + mfx[k, i] - mfx[k, i + 1]
                if m_post > 0.0:
                    e[k, i] = (e[k, i] * m_pre + efx[k, i] - efx[k, i + 1]) / m_post
                rho[k, i] = m_post / v_post


def advect_cells_y(bint first, int order, double[:, ::1] rho, double[:, ::1] e,
                   double[:, ::1] vfx, double[:, ::1] vfy, double[:, ::1] mfy,
                   double[:, ::1] efy, double[::1] dxc, double[::1] dyc, double[::1] rc,
                   int i0, int i1):
    """y sweep of cell mass and energy on columns [i0, i1), all rows (see advect_cells_x)."""
    cdef Py_ssize_t k, i, NY = rho.shape[0], don, up, dn, dif, q, c
    cdef double f, pv, sig, lim, wr, m_pre, m_post, v_post, dvx
    cdef double ra[5]
    cdef double ea[5]
    cdef double wv[5]
    cdef double wm[5]
    with nogil:
        for k in range(NY + 1):
            for i in range(i0, i1):
                f = vfy[k, i]
                if f > 0.0:
                    don = clamp(k - 1, NY); up = clamp(k - 2, NY); dn = clamp(k, NY); dif = don
                else:
                    don = clamp(k, NY); up = clamp(k + 1, NY); dn = clamp(k - 1, NY); dif = up
                if order == 1 or rho[don, i] <= 0.0:
                    mfy[k, i] = f * rho[don, i]
                    efy[k, i] = mfy[k, i] * e[don, i]
                    continue
                if order == 3:
                    for q in range(5):
                        c = clamp(don - 2 + q, NY)
                        ra[q] = rho[c, i]
                        ea[q] = e[c, i]
                        wv[q] = dxc[i] * dyc[c] * rc[c] + vfy[c + 1, i] - vfy[c, i]
                        if first:
                            wv[q] = wv[q] + vfx[c, i + 1] - vfx[c, i]
                        wm[q] = ra[q] * wv[q]
                    if positive5(wv) and positive5(wm):
                        mfy[k, i] = f * ppm_face(ra, wv, fabs(f) / wv[2], f > 0.0)
                        efy[k, i] = mfy[k, i] * ppm_face(ea, wm, fabs(mfy[k, i]) / wm[2], f > 0.0)
                        continue
                pv = dxc[i] * dyc[don] * rc[don] + vfy[don + 1, i] - vfy[don, i]
                if first:
                    pv = pv + vfx[don, i + 1] - vfx[don, i]
                sig = fabs(f) / pv
                wr = dyc[don] / dyc[dif]
                lim = limited(rho[up, i], rho[don, i], rho[dn, i], sig, wr)
                mfy[k, i] = f * (rho[don, i] + lim)
                sig = fabs(mfy[k, i]) / (rho[don, i] * pv)
                lim = limited(e[up, i], e[don, i], e[dn, i], sig, wr)
                efy[k, i] = mfy[k, i] * (e[don, i] + lim)
        for k in range(NY):
            for i in range(i0, i1):
                dvx = vfx[k, i + 1] - vfx[k, i] if first else 0.0
                pv = dxc[i] * dyc[k] * rc[k] + vfy[k + 1, i] - vfy[k, i] + dvx
                v_post = pv + vfy[k, i] - vfy[k + 1, i]
                m_pre = rho[k, i] * pv
                m_post = m_pre + mfy[k, i] - mfy[k + 1, i]
                if m_post > 0.0:
                    e[k, i] = (e[k, i] * m_pre + efy[k, i] - efy[k + 1, i]) / m_post
                rho[k, i] = m_post / v_post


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
    2 max |u|^2; beyond that it is the round-off of a near-massless node (a shell remnant of
    2e-34 of a cell beside void took dk = 1e15 at 220^2 with |u| < 1 around, then velocities
    of 1e14 and dt 1e-17). Never active elsewhere: the results are unchanged."""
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


def advect_mom_x(bint first, int order, double[:, ::1] rho, double[:, ::1] ux,
                 double[:, ::1] uy, double[:, ::1] vfy,
                 double[:, ::1] mfx, double[::1] dxc, double[::1] dyc, double[::1] rc,
                 double[::1] nflux, double[::1] mpre, double[::1] mpost,
                 double[::1] fux, double[::1] fuy, double[::1] fke, double[:, ::1] dk,
                 bint ke_fix, int k0, int k1, int i0, int i1):
    """x sweep of node momentum on node rows [k0, k1), nodes [i0, i1), on the dual grid.

    rho: cells after this sweep's cell advection (halo updated). mfx: this sweep's x mass fluxes.
    Node mass flux through the dual face at cell centre j: 1/4 of the four x-face fluxes around
    it; node masses before/after from the cells' post-sweep masses; limited upwind velocity.
    nflux, mpre, mpost, fux, fuy, fke: 1D work arrays of length >= NX + 1.
    ke_fix: the kinetic energy the remap loses at node (k, i), per unit node mass, goes to
    dk[k, i] (given the same limited upwind velocities as the momentum flux, so the sum of
    kinetic and internal energy is conserved); ke_to_cells hands it to the cells.
    """
    cdef Py_ssize_t k, i, NX = rho.shape[1], NN = NX + 1, don, up, dn, q, c
    cdef double pv0, pv1, pv2, pv3, sig, w, wdif, ax, ay, kpre, nx_, ny_, ox, oy
    cdef double wq[5]
    cdef double xa[5]
    cdef double ya[5]
    cdef bint done
    with nogil:
        for k in range(k0, k1):
            # dual-face mass flux at cell centre j (between nodes j and j+1)
            for i in range(NX):
                nflux[i] = 0.25 * (mfx[k - 1, i] + mfx[k, i] + mfx[k - 1, i + 1] + mfx[k, i + 1])
            for i in range(1, NX):
                pv0 = dxc[i - 1] * dyc[k - 1] * rc[k - 1]
                pv1 = dxc[i] * dyc[k - 1] * rc[k - 1]
                pv2 = dxc[i - 1] * dyc[k] * rc[k]
                pv3 = dxc[i] * dyc[k] * rc[k]
                if first:
                    pv0 = pv0 + vfy[k, i - 1] - vfy[k - 1, i - 1]
                    pv1 = pv1 + vfy[k, i] - vfy[k - 1, i]
                    pv2 = pv2 + vfy[k + 1, i - 1] - vfy[k, i - 1]
                    pv3 = pv3 + vfy[k + 1, i] - vfy[k, i]
                mpost[i] = 0.25 * (rho[k - 1, i - 1] * pv0 + rho[k - 1, i] * pv1
                                   + rho[k, i - 1] * pv2 + rho[k, i] * pv3)
                mpre[i] = mpost[i] - nflux[i - 1] + nflux[i]
            mpost[0] = mpost[1]; mpre[0] = mpre[1]
            mpost[NN - 1] = mpost[NN - 2]; mpre[NN - 1] = mpre[NN - 2]
            for i in range(i0 - 1, i1):
                if nflux[i] < 0.0:
                    don = i + 1; up = clamp(i + 2, NN); dn = i
                    wdif = dxc[clamp(i + 1, NX)]
                else:
                    don = i; up = clamp(i - 1, NN); dn = i + 1
                    wdif = dxc[clamp(i - 1, NX)]
                ax = ux[k, don]
                ay = uy[k, don]
                done = False
                if order == 3:
                    for q in range(5):
                        c = clamp(don - 2 + q, NN)
                        wq[q] = mpre[c]
                        xa[q] = ux[k, c]
                        ya[q] = uy[k, c]
                    if positive5(wq):
                        sig = fabs(nflux[i]) / mpre[don]
                        ax = ppm_face(xa, wq, sig, nflux[i] >= 0.0)
                        ay = ppm_face(ya, wq, sig, nflux[i] >= 0.0)
                        done = True
                if not done and order >= 2 and mpre[don] > 0.0:
                    sig = fabs(nflux[i]) / mpre[don]
                    if sig > 1.0: sig = 1.0
                    w = dxc[i]
                    ax = ax + mom_limited(ux[k, up], ux[k, don], ux[k, dn], sig, w, wdif)
                    ay = ay + mom_limited(uy[k, up], uy[k, don], uy[k, dn], sig, w, wdif)
                fux[i] = nflux[i] * ax
                fuy[i] = nflux[i] * ay
                fke[i] = 0.5 * (fux[i] * ax + fuy[i] * ay)
            for i in range(i0, i1):
                if mpost[i] <= 0.0:  # no mass around the node (void): no velocity
                    ux[k, i] = 0.0
                    uy[k, i] = 0.0
                    if ke_fix:
                        dk[k, i] = 0.0
                elif mpost[i] > 0.0:
                    # u_new m_post = u m_pre + F_in - F_out with m_pre = m_post - f_in + f_out,
                    # written as an increment: exact (no round-off) for a uniform velocity
                    ox = ux[k, i]
                    oy = uy[k, i]
                    nx_ = ox + (fux[i - 1] - ox * nflux[i - 1] - fux[i] + ox * nflux[i]) / mpost[i]
                    ny_ = oy + (fuy[i - 1] - oy * nflux[i - 1] - fuy[i] + oy * nflux[i]) / mpost[i]
                    if outflow_exceeds(nflux[i - 1], nflux[i], mpre[i]):
                        nx_ = bounded(nx_, ox, fux[i - 1], nflux[i - 1], fux[i], nflux[i])
                        ny_ = bounded(ny_, oy, fuy[i - 1], nflux[i - 1], fuy[i], nflux[i])
                    ux[k, i] = nx_
                    uy[k, i] = ny_
                    if ke_fix:
                        kpre = ox * ox + oy * oy
                        dk[k, i] = defect_bounded(0.5 * (kpre - nx_ * nx_ - ny_ * ny_) + (
                            fke[i - 1] - 0.5 * nflux[i - 1] * kpre
                            - fke[i] + 0.5 * nflux[i] * kpre) / mpost[i],
                            kpre, nx_ * nx_ + ny_ * ny_, fke[i - 1], nflux[i - 1], fke[i],
                            nflux[i])


def advect_mom_y(bint first, int order, double[:, ::1] rho, double[:, ::1] ux,
                 double[:, ::1] uy, double[:, ::1] vfx,
                 double[:, ::1] mfy, double[::1] dxc, double[::1] dyc, double[::1] rc,
                 double[:, ::1] nflux, double[:, ::1] mpre, double[:, ::1] mpost,
                 double[:, ::1] fux, double[:, ::1] fuy, double[:, ::1] fke, double[:, ::1] dk,
                 bint ke_fix, int k0, int k1, int i0, int i1):
    """y sweep of node momentum on node rows [k0, k1), node columns [i0, i1) (see advect_mom_x).

    Work arrays are 2D, node-shaped (NY+1, NX+1), so that the loops run along rows.
    nflux[k, i]: dual-face flux at the centre of cell row k, between node rows k and k+1.
    """
    cdef Py_ssize_t k, i, NY = rho.shape[0], NN = NY + 1, don, up, dn, q, c
    cdef double pv0, pv1, pv2, pv3, sig, w, wdif, ax, ay, kpre, nx_, ny_, ox, oy
    cdef double wq[5]
    cdef double xa[5]
    cdef double ya[5]
    cdef bint done
    with nogil:
        for k in range(NY):
            for i in range(i0, i1):
                nflux[k, i] = 0.25 * (mfy[k, i - 1] + mfy[k, i] + mfy[k + 1, i - 1] + mfy[k + 1, i])
        for k in range(1, NY):
            for i in range(i0, i1):
                pv0 = dxc[i - 1] * dyc[k - 1] * rc[k - 1]
                pv1 = dxc[i] * dyc[k - 1] * rc[k - 1]
                pv2 = dxc[i - 1] * dyc[k] * rc[k]
                pv3 = dxc[i] * dyc[k] * rc[k]
                if first:
                    pv0 = pv0 + vfx[k - 1, i] - vfx[k - 1, i - 1]
                    pv1 = pv1 + vfx[k - 1, i + 1] - vfx[k - 1, i]
                    pv2 = pv2 + vfx[k, i] - vfx[k, i - 1]
                    pv3 = pv3 + vfx[k, i + 1] - vfx[k, i]
                # summed in the transposed order of advect_mom_x (x/y symmetry to round-off)
                mpost[k, i] = 0.25 * (rho[k - 1, i - 1] * pv0 + rho[k, i - 1] * pv2
                                      + rho[k - 1, i] * pv1 + rho[k, i] * pv3)
                mpre[k, i] = mpost[k, i] - nflux[k - 1, i] + nflux[k, i]
        for i in range(i0, i1):
            mpost[0, i] = mpost[1, i]; mpre[0, i] = mpre[1, i]
            mpost[NN - 1, i] = mpost[NN - 2, i]; mpre[NN - 1, i] = mpre[NN - 2, i]
        for k in range(k0 - 1, k1):
            for i in range(i0, i1):
                if nflux[k, i] < 0.0:
                    don = k + 1; up = clamp(k + 2, NN); dn = k
                    wdif = dyc[clamp(k + 1, NY)]
                else:
                    don = k; up = clamp(k - 1, NN); dn = k + 1
                    wdif = dyc[clamp(k - 1, NY)]
                ax = ux[don, i]
                ay = uy[don, i]
                done = False
                if order == 3:
                    for q in range(5):
                        c = clamp(don - 2 + q, NN)
                        wq[q] = mpre[c, i]
                        xa[q] = ux[c, i]
                        ya[q] = uy[c, i]
                    if positive5(wq):
                        sig = fabs(nflux[k, i]) / mpre[don, i]
                        ax = ppm_face(xa, wq, sig, nflux[k, i] >= 0.0)
                        ay = ppm_face(ya, wq, sig, nflux[k, i] >= 0.0)
                        done = True
                if not done and order >= 2 and mpre[don, i] > 0.0:
                    sig = fabs(nflux[k, i]) / mpre[don, i]
                    if sig > 1.0: sig = 1.0
                    w = dyc[k]
                    ax = ax + mom_limited(ux[up, i], ux[don, i], ux[dn, i], sig, w, wdif)
                    ay = ay + mom_limited(uy[up, i], uy[don, i], uy[dn, i], sig, w, wdif)
                fux[k, i] = nflux[k, i] * ax
                fuy[k, i] = nflux[k, i] * ay
                fke[k, i] = 0.5 * (fux[k, i] * ax + fuy[k, i] * ay)
        for k in range(k0, k1):
            for i in range(i0, i1):
                if mpost[k, i] <= 0.0:
                    ux[k, i] = 0.0
                    uy[k, i] = 0.0
                    if ke_fix:
                        dk[k, i] = 0.0
                elif mpost[k, i] > 0.0:
                    ox = ux[k, i]
                    oy = uy[k, i]
                    nx_ = ox + (fux[k - 1, i] - ox * nflux[k - 1, i]
                                - fux[k, i] + ox * nflux[k, i]) / mpost[k, i]
                    ny_ = oy + (fuy[k - 1, i] - oy * nflux[k - 1, i]
                                - fuy[k, i] + oy * nflux[k, i]) / mpost[k, i]
                    if outflow_exceeds(nflux[k - 1, i], nflux[k, i], mpre[k, i]):
                        nx_ = bounded(nx_, ox, fux[k - 1, i], nflux[k - 1, i], fux[k, i],
                                      nflux[k, i])
                        ny_ = bounded(ny_, oy, fuy[k - 1, i], nflux[k - 1, i], fuy[k, i],
                                      nflux[k, i])
                    ux[k, i] = nx_
                    uy[k, i] = ny_
                    if ke_fix:
                        kpre = ox * ox + oy * oy
                        dk[k, i] = defect_bounded(0.5 * (kpre - nx_ * nx_ - ny_ * ny_) + (
                            fke[k - 1, i] - 0.5 * nflux[k - 1, i] * kpre
                            - fke[k, i] + 0.5 * nflux[k, i] * kpre) / mpost[k, i],
                            kpre, nx_ * nx_ + ny_ * ny_, fke[k - 1, i], nflux[k - 1, i],
                            fke[k, i], nflux[k, i])


def ke_to_cells(double[:, ::1] dk, double[:, ::1] e, double[:, ::1] rho, double[:, ::1] vol,
                bint floor, int k0, int k1, int i0, int i1):
    """Cells [k0, k1) x [i0, i1) take the mean of their four corners' kinetic-energy defect
    (per unit node mass): with node mass = 1/4 of the surrounding cell masses this returns to
    the cells exactly the kinetic energy the momentum remap lost. With `floor`, a negative
    share never takes e below 0 (the second-order remap's defect is not sign-definite, and cold
    gas has nothing to give); returns the energy that added (mass x the part not taken)."""
    cdef Py_ssize_t k, i
    cdef double de, added = 0.0
    with nogil:
        for k in range(k0, k1):
            for i in range(i0, i1):
                de = 0.25 * (dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1])
                if floor:
                    de = floored(e[k, i], de)
                    added += rho[k, i] * vol[k, i] * (de - 0.25 * (
                        dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1]))
                e[k, i] += de
    return added


def boundary_sums(double[:, ::1] fx, double[:, ::1] fy, int G, int nx, int ny):
    """Sum of x-face fluxes on the left and right boundary faces and of y-face fluxes on the
    bottom and top ones, over the interior: (left, right, bottom, top), positive = towards +."""
    cdef Py_ssize_t k, i
    cdef double l = 0.0, r = 0.0, b = 0.0, t = 0.0
    with nogil:
        for k in range(G, G + ny):
            l += fx[k, G]
            r += fx[k, G + nx]
        for i in range(G, G + nx):
            b += fy[G, i]
            t += fy[G + ny, i]
    return l, r, b, t
