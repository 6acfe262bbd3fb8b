# Shared inline kernels (cimported by the kernel modules; no Python objects, nogil).
from libc.math cimport fabs, pow


cdef inline double eos_p(double rho, double e, double gam, double rho0,
                         double c0, double nexp) noexcept nogil:
    """Three-term EOS; the ideal gas is the case c0 == 0."""
    cdef double p = (gam - 1.0) * rho * e
    if c0 > 0.0:
        p += rho0 * c0 * c0 / nexp * (pow(rho / rho0, nexp) - 1.0)
    return p


cdef inline double eos_c2(double rho, double e, double p, double gam, double rho0,
                          double c0, double nexp) noexcept nogil:
    cdef double c2 = (gam - 1.0) * (e + p / rho)
    if c0 > 0.0:
        c2 += c0 * c0 * pow(rho / rho0, nexp - 1.0)
    return c2 if c2 > 0.0 else 0.0


cdef inline double floored(double e, double de) noexcept nogil:
    """The part of a specific-energy change de that keeps e >= 0: all of it unless it is
    negative and would take e below 0 (an e already below 0 is left where it is)."""
    if de >= 0.0 or e + de >= 0.0:
        return de
    return -e if e > 0.0 else 0.0


cdef inline Py_ssize_t clamp(Py_ssize_t j, Py_ssize_t n) noexcept nogil:
    if j < 0:
        return 0
    if j >= n:
        return n - 1
    return j


# a sweep's 2D arrays: strided (the multi-material and particle sweeps), or compiled for one
# memory order (the single-material remap: rows contiguous in x, columns in y)
ctypedef fused plane:
    double[:, :]
    double[:, ::1]
    double[::1, :]


cdef inline double swept_volume(bint first, plane vol, plane own, plane other, Py_ssize_t r,
                                Py_ssize_t j) noexcept nogil:
    """Cell j of line r's volume as a sweep starts (the Lagrangian volume, written as the cell's
    volume and its face fluxes): after this sweep's fluxes own, and for the first sweep the
    other direction's too."""
    cdef double v = vol[r, j] + own[r, j + 1] - own[r, j]
    if first:
        v = v + other[r + 1, j] - other[r, j]
    return v


cdef inline void walk(bint along, Py_ssize_t r0, Py_ssize_t a, Py_ssize_t b, Py_ssize_t* r,
                      Py_ssize_t* j) noexcept nogil:
    """Line r and position j of step (a, b) of a sweep's walk over lines r0... in memory order:
    along (a line is contiguous) a counts lines and b positions; across (the y sweep's
    transposed arrays) a counts positions and b lines."""
    if along:
        r[0] = r0 + a
        j[0] = b
    else:
        r[0] = r0 + b
        j[0] = a


cdef inline Py_ssize_t blocks(int threads, Py_ssize_t r0, Py_ssize_t r1) noexcept nogil:
    """How many blocks the lines [r0, r1) are cut into for `threads` threads: one per thread, at
    least 8 lines each (cut() cuts at multiples of 8), at least one."""
    cdef Py_ssize_t nb = threads
    if nb > (r1 - r0) // 8:
        nb = (r1 - r0) // 8
    return nb if nb > 1 else 1


cdef inline Py_ssize_t cut(Py_ssize_t r0, Py_ssize_t r1, Py_ssize_t blk,
                           Py_ssize_t nb) noexcept nogil:
    """The first line of block blk of nb over the lines [r0, r1): equal blocks, cut at
    multiples of 8 lines from r0 (64 bytes of doubles: where the lines are adjacent in memory,
    two threads never write one cache line)."""
    cdef Py_ssize_t c
    if blk >= nb:
        return r1
    c = (r1 - r0) * blk // nb
    return r0 + c - c % 8


cdef inline double limited(double up, double don, double down, double sigma,
                           double wratio) noexcept nogil:
    """(1 - sigma) * the van Leer-type limited slope term of CloverLeaf's cell advection
    (the paper's §2.1a), zero unless the differences agree in sign; wratio = donor width over the
    upwind-side width."""
    cdef double duw = don - up, ddw = down - don, a, b, c
    if duw * ddw <= 0.0:
        return 0.0
    a = fabs(duw)
    b = fabs(ddw)
    c = (1.0 / 6.0) * ((1.0 + sigma) * wratio * a + (2.0 - sigma) * b)
    if b < a: a = b
    if c < a: a = c
    return (1.0 - sigma) * (a if ddw > 0.0 else -a)


# ---- the concentration method (the paper's §3), shared by _multi and _particles -----------------

cdef inline int conc_class(double vD, double vA, double vU) noexcept nogil:
    """A donor material's priority class for a face's flux (vD, vA, vU: its fractions in the
    donor, the acceptor, the donor's far side): 0 in the acceptor and not behind, 1 in the
    acceptor and behind, 2 in neither, 3 only behind; -1 absent from the donor."""
    if vD <= 0.0:
        return -1
    if vA > 0.0:
        return 1 if vU > 0.0 else 0
    return 3 if vU > 0.0 else 2


cdef inline double conc_fill_class(double* avail, double* room, int* cls, Py_ssize_t nm, int c,
                                   double R, double sgn, double[:, :, :] fv, Py_ssize_t r,
                                   Py_ssize_t j) noexcept nogil:
    """Fill the volume R from the materials of class c, pro rata by avail, never more of a
    material than room holds (avail, room, cls: nm values, the caller's per-thread work; room:
    what the donor still holds of each after its other face, other_face()); adds the signed
    volumes to fv[:, r, j]. Returns what is still missing."""
    cdef Py_ssize_t m
    cdef double tot = 0.0, take, share, short = 0.0
    if R <= 0.0:
        return R
    for m in range(nm):
        if cls[m] == c:
            tot += avail[m]
    if tot <= 0.0:
        return R
    take = R if R < tot else tot
    for m in range(nm):
        if cls[m] == c:
            share = take * avail[m] / tot
            if share > room[m] and room[m] < avail[m]:
                # the donor's other face took part of it already: no more than what is left
                short += share - room[m]
                share = room[m]
            fv[m, r, j] += sgn * share
    return R - take + short


cdef inline double conc_fill(double* avail, double* room, int* cls, Py_ssize_t nm, double R,
                             double sgn, double[:, :, :] fv, Py_ssize_t r,
                             Py_ssize_t j) noexcept nogil:
    """Fill the volume R class by class, pro rata within a class, never more of a material than
    room holds; adds the signed volumes to fv[:, r, j]. Returns what is still missing."""
    cdef int c
    for c in range(4):
        R = conc_fill_class(avail, room, cls, nm, c, R, sgn, fv, r, j)
    return R


cdef inline double other_face(double[:, :, :] f, Py_ssize_t m, Py_ssize_t r, Py_ssize_t j,
                              double sgn) noexcept nogil:
    """What the donor of face j (flux sign sgn) has already given of material m at its other
    face in this sweep, by the face flux array f (volume or mass): a donor whose two faces both
    take from it is walked at its left face j - 1 first, so with sgn > 0 that face's outflow
    (f < 0 there) is known; else 0."""
    if sgn > 0.0 and j >= 1 and f[m, r, j - 1] < 0.0:
        return -f[m, r, j - 1]
    return 0.0


cdef inline double room_left(double avail, double rhoD, double[:, :, :] fv, Py_ssize_t m,
                             Py_ssize_t r, Py_ssize_t j, double sgn) noexcept nogil:
    """The volume of material m (avail of it in the donor, at density rhoD) that face j may
    still take: what its other face has not taken (other_face), so that a material's two
    outflows never take more mass than the donor holds (conc_fill; with cap_to for the mass
    flux). A massless void keeps its whole avail: its volume is not a conserved quantity, and
    the sweeps have always let both faces draw on it."""
    cdef double left
    if rhoD <= 0.0:
        return avail
    left = avail - other_face(fv, m, r, j, sgn)
    return left if left > 0.0 else 0.0


cdef inline void cap_to(double* fm, double* fe, double room) noexcept nogil:
    """A mass flux (and its energy flux) held to the mass room the donor still has of it."""
    cdef double a = fabs(fm[0])
    if a > room:
        if room > 0.0:
            fe[0] *= room / a
            fm[0] *= room / a
        else:
            fm[0] = 0.0
            fe[0] = 0.0


cdef inline void material_flux(int order, double fvol, double sgn, double vD, double rU,
                               double rD, double rA, double eU, double eD, double eA,
                               bint smooth, double* fm, double* fe) noexcept nogil:
    """Mass and energy flux of a material's volume flux fvol out of a donor holding volume vD of
    it: donor state, plus (order 2, where up-, donor and downwind cells all hold it) the limited
    correction; never more mass than the donor holds."""
    cdef double lim = 0.0, mD = rD * vD
    if order >= 2 and smooth:
        lim = limited(rU, rD, rA, fabs(fvol) / vD, 1.0)
    fm[0] = fvol * (rD + lim)
    if fabs(fm[0]) > mD:
        fm[0] = sgn * mD
    lim = 0.0
    if order >= 2 and smooth:
        lim = limited(eU, eD, eA, fabs(fm[0]) / mD, 1.0)
    fe[0] = fm[0] * (eD + lim)


# A material's remaining mass or volume below REMNANT of what passed through a cell in a sweep
# is a round-off remnant (the material has just left): the quotients mass / volume and
# energy / mass of two cancelled sums are noise there.
cdef inline double REMNANT() noexcept nogil:
    return 1e-9


cdef inline void widen(double* b, double vfo, double ro, double eo, double thr) noexcept nogil:
    """Widen the bounds b = (rho_lo, rho_hi, e_lo, e_hi) by an old cell state that held more
    than the fraction thr of the material (and some mass)."""
    if vfo <= thr or ro <= 0.0:
        return
    if ro < b[0]:
        b[0] = ro
    if ro > b[1]:
        b[1] = ro
    if eo < b[2]:
        b[2] = eo
    if eo > b[3]:
        b[3] = eo


cdef inline void remnant_bounds(double* b, double[:, :, ::1] prev, double[:, :, :] vf,
                                double[:, :, :] rho_m, double[:, :, :] e_m, Py_ssize_t m,
                                Py_ssize_t r, Py_ssize_t j) noexcept nogil:
    """The bounds b of settle() for material m in cell (r, j) of a sweep's line: the old states
    of j - 1 (kept in prev[:, m, r] by the caller's cell loop), j and j + 1 where they held it as more
    than a remnant (1e-9 of the cell); if none did, where they held any (a remnant's state was
    bounded when it was made), so that a remnant between cells without the material is bounded
    too (tests/stability/test_hard_cases.py, test_shell_grid_full_resolution_small_step)."""
    cdef double thr = 1e-9
    while True:  # with the remnant threshold, then (if no neighbour passed it) without
        b[0] = 1e300
        b[1] = -1e300
        b[2] = 1e300
        b[3] = -1e300
        widen(b, prev[0, m, r], prev[1, m, r], prev[2, m, r], thr)
        widen(b, vf[m, r, j], rho_m[m, r, j], e_m[m, r, j], thr)
        if j + 1 < vf.shape[2]:
            widen(b, vf[m, r, j + 1], rho_m[m, r, j + 1], e_m[m, r, j + 1], thr)
        if b[1] >= b[0] or thr == 0.0:
            return
        thr = 0.0


cdef inline void settle(double V0, double M0, double through_v, double through_m,
                        double vcell, double* vm, double* mm, double* em, double* b, double* rn,
                        double* en) noexcept nogil:
    """A material's density rn and specific energy en in a cell after a sweep from its volume
    vm, mass mm and energy em (V0, M0: before; through_*: the absolute face fluxes; vcell: the
    cell's volume). A remnant -- below REMNANT of what passed through, or below 1e-12 of the
    cell, where the quotients are noise -- gets rn, en bounded by b (widen) and the volume
    mm / rn: mass exact, the energy changed by the remnant's mass times the correction. No mass:
    rn = en = 0."""
    cdef double r
    if vm[0] < 0.0:
        vm[0] = 0.0
    if mm[0] <= 0.0:
        rn[0] = 0.0
        en[0] = 0.0
        return
    if (vm[0] > REMNANT() * (V0 + through_v) and mm[0] > REMNANT() * (M0 + through_m)
            and vm[0] > 1e-12 * vcell) or b[1] < b[0]:
        if vm[0] > 0.0:
            rn[0] = mm[0] / vm[0]
            en[0] = em[0] / mm[0]
        else:
            rn[0] = 0.0  # (no bounds: cannot happen, mass comes from a neighbour that had it)
            en[0] = 0.0
        return
    r = mm[0] / vm[0] if vm[0] > 0.0 else b[1]
    rn[0] = b[0] if r < b[0] else (b[1] if r > b[1] else r)
    r = em[0] / mm[0]
    en[0] = b[2] if r < b[2] else (b[3] if r > b[3] else r)
    vm[0] = mm[0] / rn[0]
    em[0] = mm[0] * en[0]


# ---- the grid-form cell update of a sweep, shared by _multi and _particles ----------------------
# After a sweep's face fluxes, its cell update walks the cells of its lines in memory order
# (walk()); on each line, prev[:, m, r] holds the old state of the cell before (remnant_bounds).

ctypedef struct CellSums:
    # what a cell's materials hold after the sweep: volume, mass, energy (mass from materials
    # with mass only)
    double v
    double m
    double e


cdef inline Py_ssize_t cell_walk(double[:, :, ::1] prev, Py_ssize_t nm, Py_ssize_t r0,
                                 Py_ssize_t r1, Py_ssize_t NC, bint along,
                                 Py_ssize_t* inner) noexcept nogil:
    """Start the cell update of the lines [r0, r1) of NC cells: no cell before the first on any
    line (prev[0] = 0). Returns the walk's outer extent; inner <- its inner one (walk())."""
    cdef Py_ssize_t r, m
    for r in range(r0, r1):
        for m in range(nm):
            prev[0, m, r] = 0.0
    inner[0] = NC if along else r1 - r0
    return r1 - r0 if along else NC


cdef inline void sweep_cell(bint along, Py_ssize_t r0, Py_ssize_t a, Py_ssize_t b, bint first,
                            double[:, :] vol, double[:, :] own, double[:, :] other,
                            Py_ssize_t* r, Py_ssize_t* j, double* pv, double* vpost,
                            CellSums* tot) noexcept nogil:
    """Cell (r, j) of step (a, b) of the cell walk (walk()): pv its volume as the sweep starts
    (swept_volume), vpost after the sweep's fluxes own; its sums tot start at 0
    (add_material())."""
    walk(along, r0, a, b, r, j)
    pv[0] = swept_volume(first, vol, own, other, r[0], j[0])
    vpost[0] = pv[0] + own[r[0], j[0]] - own[r[0], j[0] + 1]
    tot.v = 0.0
    tot.m = 0.0
    tot.e = 0.0


cdef inline void add_material(CellSums* tot, double vm, double mm, double em) noexcept nogil:
    """A material's volume vm, mass mm and energy em after the sweep into its cell's sums."""
    tot.v += vm
    if mm > 0.0:
        tot.m += mm
        tot.e += em


cdef inline double grid_material(double pv, double vpost, double dv, double dm, double de,
                                 double[:, :, ::1] prev, double[:, :, :] vf,
                                 double[:, :, :] rho_m, double[:, :, :] e_m,
                                 double[:, :, :] fv, double[:, :, :] fm, double[:, :, :] fe,
                                 Py_ssize_t m, Py_ssize_t r, Py_ssize_t j, double* vm,
                                 double* mm, double* em) noexcept nogil:
    """Material m's grid form in cell (r, j) after a sweep (pv, vpost: the cell's volume before
    and after it): its old content, plus the face fluxes fv, fm, fe in at face j and out at
    j + 1, plus, where dv > 0, the volume dv, mass dm and energy de of particles deleted into
    it; then settle() within remnant_bounds(). vm, mm, em <- its volume, mass and energy;
    rho_m, e_m <- its density and specific energy, vf <- its volume (the caller normalises);
    prev[:, m, r] <- the cell's old state (for the next cell). Returns the old mass."""
    cdef double vf_old = vf[m, r, j], rho_old = rho_m[m, r, j], e_old = e_m[m, r, j]
    cdef double V0 = vf[m, r, j] * pv
    cdef double M0 = rho_m[m, r, j] * V0
    cdef double thv = fabs(fv[m, r, j]) + fabs(fv[m, r, j + 1])
    cdef double thm = fabs(fm[m, r, j]) + fabs(fm[m, r, j + 1])
    cdef double rn = 0.0, en = 0.0  # (settle() sets both)
    cdef double bnd[4]
    vm[0] = V0 + fv[m, r, j] - fv[m, r, j + 1]
    mm[0] = M0 + fm[m, r, j] - fm[m, r, j + 1]
    em[0] = M0 * e_m[m, r, j] + fe[m, r, j] - fe[m, r, j + 1]
    if dv > 0.0:
        vm[0] += dv
        mm[0] += dm
        em[0] += de
        thv += dv
        thm += dm
    if mm[0] <= 0.0:  # no mass: what settle() does there (rn = en = 0), without the bounds
        if vm[0] < 0.0:
            vm[0] = 0.0
    else:  # (a NaN mass too: settle() carries it on, for the run's non-finite check)
        remnant_bounds(bnd, prev, vf, rho_m, e_m, m, r, j)
        settle(V0, M0, thv, thm, vpost, vm, mm, em, bnd, &rn, &en)
    prev[0, m, r] = vf_old
    prev[1, m, r] = rho_old
    prev[2, m, r] = e_old
    rho_m[m, r, j] = rn
    e_m[m, r, j] = en
    vf[m, r, j] = vm[0]
    return M0


# ---- PPM (Colella & Woodward 1984; docs/method.md, "PPM remap") --------------------------------
# Cell averages a_j on cells of widths w_j (the sweep's coordinate: volume for density, mass for
# specific energy and velocity). Non-uniform formulas of CW84 eqs. (1.6)-(1.8), the parabola's
# monotonicity constraint (1.10), and its average over the part of the donor that crosses a face.

cdef inline double ppm_slope(double am, double a, double ap, double wm, double w,
                             double wp) noexcept nogil:
    """The monotonised mean slope delta_m a_j (CW84 eqs. 1.7, 1.8): 0 at an extremum, else the
    slope at most twice either one-sided difference."""
    cdef double dl = a - am, dr = ap - a, d, lim
    if dl * dr <= 0.0:
        return 0.0
    d = w / (wm + w + wp) * ((2.0 * wm + w) / (wp + w) * dr + (w + 2.0 * wp) / (wm + w) * dl)
    lim = 2.0 * fabs(dl)
    if 2.0 * fabs(dr) < lim:
        lim = 2.0 * fabs(dr)
    if fabs(d) < lim:
        lim = fabs(d)
    return lim if d > 0.0 else -lim


cdef inline double ppm_edge(double a1, double a2, double w0, double w1,
                            double w2, double w3, double s1, double s2) noexcept nogil:
    """The value at the edge between cells 1 and 2 (CW84 eq. 1.6) from the averages a1, a2,
    widths w0..w3 and the monotonised slopes s1, s2 of cells 1 and 2; held between a1 and a2
    (it is there in exact arithmetic when s1, s2 are monotonised)."""
    cdef double v, lo, hi
    v = (a1 + w1 / (w1 + w2) * (a2 - a1) + 1.0 / (w0 + w1 + w2 + w3) * (
        2.0 * w2 * w1 / (w1 + w2) * ((w0 + w1) / (2.0 * w1 + w2) - (w3 + w2) / (2.0 * w2 + w1))
        * (a2 - a1) - w1 * (w0 + w1) / (2.0 * w1 + w2) * s2
        + w2 * (w2 + w3) / (w1 + 2.0 * w2) * s1))
    lo = a1 if a1 < a2 else a2
    hi = a2 if a1 < a2 else a1
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


cdef inline double ppm_face(double* a, double* w, double x, bint right) noexcept nogil:
    """Mean of the donor's (a[2]) monotonised parabola over the fraction x of its width next to
    its right edge (right) or left edge, from the five averages a[0..4] and widths w[0..4]."""
    cdef double s1, s2, s3, aL, aR, da, a6, q
    s1 = ppm_slope(a[0], a[1], a[2], w[0], w[1], w[2])
    s2 = ppm_slope(a[1], a[2], a[3], w[1], w[2], w[3])
    s3 = ppm_slope(a[2], a[3], a[4], w[2], w[3], w[4])
    aL = ppm_edge(a[1], a[2], w[0], w[1], w[2], w[3], s1, s2)
    aR = ppm_edge(a[2], a[3], w[1], w[2], w[3], w[4], s2, s3)
    # monotonicity (CW84 eq. 1.10): flat at an extremum, else no new extremum inside the cell
    if (aR - a[2]) * (a[2] - aL) <= 0.0:
        return a[2]
    da = aR - aL
    q = da * (a[2] - 0.5 * (aL + aR))
    if q > da * da / 6.0:
        aL = 3.0 * a[2] - 2.0 * aR
    elif q < -da * da / 6.0:
        aR = 3.0 * a[2] - 2.0 * aL
    da = aR - aL
    a6 = 6.0 * a[2] - 3.0 * (aL + aR)
    if x > 1.0:
        x = 1.0
    if right:
        return aR - 0.5 * x * (da - (1.0 - 2.0 * x / 3.0) * a6)
    return aL + 0.5 * x * (da + (1.0 - 2.0 * x / 3.0) * a6)


cdef inline bint positive5(double* w) noexcept nogil:
    """All five widths of a PPM stencil positive (else the caller falls back to order 2)."""
    return w[0] > 0.0 and w[1] > 0.0 and w[2] > 0.0 and w[3] > 0.0 and w[4] > 0.0
