# Multi-material kernels (the paper's §1, §2.1 item 2, §3): per-material EOS, the equal-divergence
# Lagrangian closure with void, and the remap with the concentration method.
#
# Per-material arrays vf, rho_m, e_m: (nmat, NY, NX) volume fraction, density, specific internal
# energy (cells, ghost layers as in _lagrange.pyx). eosp: (nmat, 5) rows (gamma, rho0, c0, n,
# is_void). Cell totals rho (mass / volume) and e (energy / mass) are kept consistent with them.
# A single-material scene never calls these kernels.
# The kernels take their arrays grouped by role (docs/decisions.md, "Multi-material kernels:
# arrays by role"): Materials (the state's material and cell arrays), MaterialEOS (the EOS
# parameters, the material pressures, the PdV's scratch), SweepFaces (one sweep direction's
# face arrays), SweepWork (the sweeps' per-thread scratch) and _lagrange.GridAxes.

from libc.math cimport sqrt, fabs

from cython.parallel cimport prange

import numpy as np

from mmpc._inline cimport (CellSums, add_material, cap_to, cell_walk, clamp, conc_class, conc_fill,
                            cut, eos_c2, eos_p, floored, grid_material, material_flux, other_face,
                            positive5, ppm_face, room_left, swept_volume, sweep_cell, walk)
from mmpc._lagrange cimport GridAxes

cdef double VF_SOUND = 1e-4   # fractions below this do not limit the time step (they carry
#                              less than 1e-4 of the cell pressure)


cdef class Materials:
    """A multi-material state's cell arrays as the kernels take them: per material vf, rho_m,
    e_m (nmat, lines, cells) and the cell totals rho, e (lines, cells) kept consistent with
    them. Materials.of(state): the state's; transposed(): the same arrays with the cells' two
    axes swapped (the y sweep's lines are the columns). `arrays` keeps what was given, by
    name. (Its members: _multi.pxd.)"""

    def __init__(self, vf, rho_m, e_m, rho, e):
        self.arrays = dict(vf=vf, rho_m=rho_m, e_m=e_m, rho=rho, e=e)
        self.vf = vf
        self.rho_m = rho_m
        self.e_m = e_m
        self.rho = rho
        self.e = e

    @staticmethod
    def of(state):
        return Materials(state.vf, state.rho_m, state.e_m, state.rho, state.e)

    def transposed(self):
        return Materials(**{k: a.swapaxes(-1, -2) for k, a in self.arrays.items()})


cdef class MaterialEOS:
    """The materials' equations of state as the PdV takes them: eosp (nmat, 5) rows (gamma,
    rho0, c0, n, is_void), pm (nmat, NY, NX) each material's pressure; dvm (nmat), its own
    scratch (split_dv)."""
    cdef double[:, ::1] eosp
    cdef double[:, :, ::1] pm
    cdef double[::1] dvm

    def __init__(self, double[:, ::1] eosp, double[:, :, ::1] pm):
        self.eosp = eosp
        self.pm = pm
        self.dvm = np.zeros(eosp.shape[0])


cdef class SweepFaces:
    """One sweep direction's face arrays, indexed [line, face along the sweep] (the y sweep's
    are the transposed views): own (lines, cells+1) the step's face volume fluxes along the
    sweep, other (lines+1, cells) those across (the first sweep's pre-sweep volume,
    _inline.swept_volume); out: fv, fm, fe (nmat, lines, cells+1) each material's volume, mass
    and energy flux, mf, ef (lines, cells+1) their sums. `arrays` keeps what was given. (Its
    members: _multi.pxd.)"""

    def __init__(self, own, other, mf, ef, fv, fm, fe):
        self.arrays = dict(own=own, other=other, mf=mf, ef=ef, fv=fv, fm=fm, fe=fe)
        self.own = own
        self.other = other
        self.mf = mf
        self.ef = ef
        self.fv = fv
        self.fm = fm
        self.fe = fe


cdef class SweepWork:
    """The multi-material sweeps' scratch, allocated once: avail, room, cls (threads, >= nmat)
    one row per block of lines (rows of at least 128 bytes, so that two threads never write one cache
    line); prev (3, nmat, lines) the previous cell's old vf, rho_m, e_m on each line
    (_inline.grid_material)."""
    cdef double[:, ::1] avail, room
    cdef int[:, ::1] cls
    cdef double[:, :, ::1] prev

    def __init__(self, int threads, int nmat, shape):
        self.avail = np.zeros((threads, max(16, nmat)))
        self.room = np.zeros((threads, max(16, nmat)))
        self.cls = np.zeros((threads, max(32, nmat)), np.int32)
        self.prev = np.zeros((3, nmat, max(shape[0], shape[1])))


def eos_mm(double[:, :, ::1] vf, double[:, :, ::1] rho_m, double[:, :, ::1] e_m,
           double[:, ::1] eosp, double[:, :, ::1] pm, double[:, ::1] p, double[:, ::1] cs,
           int k0, int k1, int i0, int i1):
    """Material pressures pm, cell pressure p = sum vf pm, sound speed cs = max over the
    materials present (vf > 1e-8) of their own. Void and absent materials have pm = 0."""
    cdef Py_ssize_t m, k, i, nm = vf.shape[0]
    cdef double pc, cmax, c2, r
    with nogil:
        for k in range(k0, k1):
            for i in range(i0, i1):
                pc = 0.0
                cmax = 0.0
                for m in range(nm):
                    r = rho_m[m, k, i]
                    if vf[m, k, i] <= 0.0 or r <= 0.0 or eosp[m, 4] != 0.0:
                        pm[m, k, i] = 0.0
                        continue
                    pm[m, k, i] = eos_p(r, e_m[m, k, i], eosp[m, 0], eosp[m, 1], eosp[m, 2],
                                        eosp[m, 3])
                    pc += vf[m, k, i] * pm[m, k, i]
                    if vf[m, k, i] > VF_SOUND:
                        c2 = eos_c2(r, e_m[m, k, i], pm[m, k, i], eosp[m, 0], eosp[m, 1],
                                    eosp[m, 2], eosp[m, 3])
                        if c2 > cmax:
                            cmax = c2
                p[k, i] = pc
                cs[k, i] = sqrt(cmax)


cdef inline void split_dv(double dV, double vol, Py_ssize_t k, Py_ssize_t i,
                          double[:, :, :] vf, double[:, ::1] eosp, double* dvm,
                          Py_ssize_t nm) noexcept nogil:
    """Share the cell's Lagrangian volume change dV among its materials: equal divergence
    (dV_m = vf_m dV), except that compression is taken by the void first."""
    cdef Py_ssize_t m
    cdef double vvoid = 0.0, vmat = 0.0, dvoid, rest
    for m in range(nm):
        if eosp[m, 4] != 0.0:
            vvoid += vf[m, k, i] * vol
        else:
            vmat += vf[m, k, i] * vol
    if dV < 0.0 and vvoid > 0.0:
        dvoid = dV if dV > -vvoid else -vvoid
        rest = dV - dvoid
        if vmat <= 0.0:
            dvoid = dV
            rest = 0.0
        for m in range(nm):
            if eosp[m, 4] != 0.0:
                dvm[m] = dvoid * vf[m, k, i] * vol / vvoid
            else:
                dvm[m] = rest * vf[m, k, i] * vol / vmat if vmat > 0.0 else 0.0
    else:
        for m in range(nm):
            dvm[m] = dV * vf[m, k, i]


def pdv_mm_predict(double dt, Materials mats, MaterialEOS eos, double[:, ::1] q,
                   double[:, ::1] ux0, double[:, ::1] uy0, GridAxes axes, double[:, ::1] p,
                   int k0, int k1, int i0, int i1):
    """The PdV predictor in mixed cells (equal divergence; each material works with its own
    pressure): the half-step volume change from the node velocities ux0, uy0 at n;
    eos.pm <- the material pressures at n+1/2 and p <- the sum of their fractions times them
    (nothing else written)."""
    _pdv_mm(True, dt, mats, eos, q, ux0, uy0, None, None, axes, p, k0, k1, i0, i1)


def pdv_mm_correct(Materials mats, MaterialEOS eos, double[:, ::1] q, double[:, ::1] vfx,
                   double[:, ::1] vfy, GridAxes axes, int k0, int k1, int i0, int i1):
    """The PdV corrector in mixed cells: the full step with the face fluxes vfx, vfy and
    eos.pm(n+1/2): mats' vf, rho_m, e_m, rho, e <- the Lagrangian state (fractions change only
    where void closes)."""
    _pdv_mm(False, 0.0, mats, eos, q, None, None, vfx, vfy, axes, None, k0, k1, i0, i1)


cdef void _pdv_mm(bint predict, double dt, Materials mats, MaterialEOS eos, double[:, ::1] q,
                  double[:, ::1] ux0, double[:, ::1] uy0, double[:, ::1] vfx,
                  double[:, ::1] vfy, GridAxes axes, double[:, ::1] p, int k0, int k1, int i0,
                  int i1) noexcept:
    """pdv_mm_predict (predict: ux0, uy0, p given) or pdv_mm_correct (vfx, vfy given)."""
    cdef double[:, :, :] vf = mats.vf, rho_m = mats.rho_m, e_m = mats.e_m
    cdef double[:, :] rho = mats.rho, e = mats.e
    cdef double[:, ::1] eosp = eos.eosp
    cdef double[:, :, ::1] pm = eos.pm
    cdef double[::1] dvm = eos.dvm
    cdef double[::1] dxc = axes.dxc, dyc = axes.dyc, rc = axes.rc, ry = axes.ry
    cdef Py_ssize_t m, k, i, nm = vf.shape[0]
    cdef double vol, dV, vm, mm, r1, e1, pc, mtot, etot, vnew
    with nogil:
        for k in range(k0, k1):
            for i in range(i0, i1):
                vol = dxc[i] * dyc[k] * rc[k]
                if predict:
                    dV = 0.25 * dt * (dyc[k] * rc[k] * (ux0[k, i + 1] + ux0[k + 1, i + 1]
                                                        - ux0[k, i] - ux0[k + 1, i])
                                      + dxc[i] * (ry[k + 1] * (uy0[k + 1, i] + uy0[k + 1, i + 1])
                                                  - ry[k] * (uy0[k, i] + uy0[k, i + 1])))
                else:
                    dV = vfx[k, i + 1] - vfx[k, i] + vfy[k + 1, i] - vfy[k, i]
                    if dV == 0.0 and q[k, i] == 0.0:
                        continue  # no volume change, no work: the state stays, bit for bit
                split_dv(dV, vol, k, i, vf, eosp, &dvm[0], nm)
                vnew = vol + dV
                pc = 0.0
                mtot = 0.0
                etot = 0.0
                for m in range(nm):
                    vm = vf[m, k, i] * vol
                    mm = rho_m[m, k, i] * vm
                    if eosp[m, 4] != 0.0 or mm <= 0.0 or vm + dvm[m] <= 0.0:
                        if not predict:
                            vf[m, k, i] = (vm + dvm[m]) / vnew if vm + dvm[m] > 0.0 else 0.0
                        else:
                            pm[m, k, i] = 0.0
                        continue
                    e1 = e_m[m, k, i] - (pm[m, k, i] + q[k, i]) * dvm[m] / mm
                    r1 = mm / (vm + dvm[m])
                    if predict:
                        pm[m, k, i] = eos_p(r1, e1, eosp[m, 0], eosp[m, 1], eosp[m, 2],
                                            eosp[m, 3])
                        pc += (vm + dvm[m]) / vnew * pm[m, k, i]
                    else:
                        e_m[m, k, i] = e1
                        rho_m[m, k, i] = r1
                        vf[m, k, i] = (vm + dvm[m]) / vnew
                        mtot += mm
                        etot += mm * e1
                if predict:
                    p[k, i] = pc
                else:
                    rho[k, i] = mtot / vnew
                    e[k, i] = etot / mtot if mtot > 0.0 else 0.0


def advect_mm(bint first, int order, Materials mats, double[:, :] vol, SweepFaces faces,
              SweepWork work, int r0, int r1):
    """One directional sweep of every material, on lines r in [r0, r1) (rows for the x sweep;
    the y sweep passes every array transposed, so a line is a column: mats.transposed(), the
    y SweepFaces, vol.T).

    faces: this sweep's face volume fluxes own (lines, cells+1), the other direction's other
    (lines+1, cells) for the pre-sweep volume of the first sweep; vol: cell volumes.
    Each face's flux is filled from the donor's materials by the concentration method: first
    those also in the acceptor, then the others, last those only on the donor's far side; never
    more of a material than the donor holds; materials of one class share pro rata. Within the
    first group a material that is not also on the far side goes first (the trailing edge of a
    body: the body's material leaves before the one that follows it).
    Each material's mass and energy flux: its donor state plus, for order 2, the limited
    correction (material_flux); order 3, PPM where the five cells around the donor hold it
    (ppm_material), else as order 2.
    Out: faces.fv, fm, fe (nmat, lines, cells+1) material volume, mass, energy fluxes; mf, ef
    their sums; mats' vf, rho_m, e_m, rho, e updated in place. work (SweepWork): one row of
    avail, cls per block of lines; the lines are cut into that many blocks, run on as many
    threads (the lines are independent: the result does not depend on the blocks).
    A material whose remaining mass or volume is a round-off remnant of what passed through the
    cell (below REMNANT of it: it has just left) gets its density and specific energy bounded by
    the old values of the cell and its two neighbours, its volume following from the mass
    (_inline.grid_material): the quotient of two cancelled sums is noise, so a remnant's
    state never leaves the range its neighbours held. Mass is exact; the energy changes by the
    remnant's mass times the correction.
    """
    cdef Py_ssize_t blk, nb = work.avail.shape[0]
    if nb > r1 - r0:
        nb = r1 - r0
    if nb <= 1:
        with nogil:
            _mm_lines(first, order, mats, vol, faces, &work.avail[0, 0], &work.room[0, 0],
                      &work.cls[0, 0], r0,
                      r1, work.prev)
        return
    with nogil:
        for blk in prange(nb, num_threads=nb, schedule="static"):
            _mm_lines(first, order, mats, vol, faces, &work.avail[blk, 0], &work.room[blk, 0],
                      &work.cls[blk, 0],
                      cut(r0, r1, blk, nb), cut(r0, r1, blk + 1, nb), work.prev)


cdef inline bint ppm_material(double fvol, double sgn, double vD, double[:, :, :] vf,
                             double[:, :, :] rho_m, double[:, :, :] e_m, Py_ssize_t m,
                             Py_ssize_t r, Py_ssize_t D, Py_ssize_t NC, double* pv,
                             double* fm, double* fe) noexcept nogil:
    """Order 3: material m's mass and energy flux for its volume flux fvol out of donor D (which
    holds the volume vD of it) from PPM on the five cells D-2..D+2 of line r, when every one
    holds the material (else False: the caller takes order 2). The parabola of rho_m in the
    cells' volume coordinate (widths pv, the pre-sweep volumes), of e_m in the mass coordinate
    (widths rho_m pv), each averaged over the crossing fraction of the donor's material
    (|fvol| / vD, |fm| / mD); never more mass than the donor holds."""
    cdef double ra[5]
    cdef double ea[5]
    cdef double wm[5]
    cdef double mD = rho_m[m, r, D] * vD
    cdef Py_ssize_t q, c
    for q in range(5):
        c = clamp(D - 2 + q, NC)
        if vf[m, r, c] <= 0.0:
            return False
        ra[q] = rho_m[m, r, c]
        ea[q] = e_m[m, r, c]
        wm[q] = ra[q] * pv[q]
    if not (positive5(pv) and positive5(wm)) or vD <= 0.0:
        return False
    fm[0] = fvol * ppm_face(ra, pv, fabs(fvol) / vD, sgn > 0.0)
    if fabs(fm[0]) > mD:
        fm[0] = sgn * mD
    fe[0] = fm[0] * ppm_face(ea, wm, fabs(fm[0]) / mD, sgn > 0.0)
    return True


cdef void _mm_lines(bint first, int order, Materials mats, double[:, :] vol, SweepFaces faces,
                    double* av, double* room, int* cl, Py_ssize_t rb0, Py_ssize_t rb1,
                    double[:, :, ::1] prev) noexcept nogil:
    """advect_mm on the lines [rb0, rb1) (one block), av, room, cl its work. A material's
    outflows at a donor's two faces together take no more than it holds (other_face)."""
    cdef double[:, :, :] vf = mats.vf, rho_m = mats.rho_m, e_m = mats.e_m
    cdef double[:, :] rho = mats.rho, e = mats.e
    cdef double[:, :] own = faces.own, other = faces.other, mf = faces.mf, ef = faces.ef
    cdef double[:, :, :] fv = faces.fv, fm = faces.fm, fe = faces.fe
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], m, D, A, U, c, a, b, outer, inner
    cdef Py_ssize_t r = 0, j = 0  # set by walk() / sweep_cell() before they are read
    cdef double f, sgn, pvD, taken
    cdef CellSums tot
    cdef double pv = 0.0, vpost = 0.0, vm = 0.0, mm = 0.0, em = 0.0  # set by sweep_cell() and
    #                                                                 grid_material() likewise
    cdef double pv5[5]
    # lines are independent: walk them in memory order (the y sweep's transposed arrays are
    # contiguous across lines, so there the faces and cells go line-interleaved)
    cdef bint along = vf.strides[2] <= vf.strides[1]
    outer = rb1 - rb0 if along else NC + 1
    inner = NC + 1 if along else rb1 - rb0
    for a in range(outer):
        for b in range(inner):
            walk(along, rb0, a, b, &r, &j)
            f = own[r, j]
            if f > 0.0:
                D = clamp(j - 1, NC); A = clamp(j, NC); U = clamp(j - 2, NC); sgn = 1.0
            else:
                D = clamp(j, NC); A = clamp(j - 1, NC); U = clamp(j + 1, NC); sgn = -1.0
            pvD = swept_volume(first, vol, own, other, r, D)
            if order == 3:
                for c in range(5):
                    pv5[c] = swept_volume(first, vol, own, other, r, clamp(D - 2 + c, NC))
            for m in range(nm):
                av[m] = vf[m, r, D] * pvD
                cl[m] = conc_class(vf[m, r, D], vf[m, r, A], vf[m, r, U])
                fv[m, r, j] = 0.0
                room[m] = room_left(av[m], rho_m[m, r, D], fv, m, r, j, sgn)
            conc_fill(av, room, cl, nm, fabs(f), sgn, fv, r, j)
            mf[r, j] = 0.0
            ef[r, j] = 0.0
            for m in range(nm):
                if fv[m, r, j] == 0.0 or rho_m[m, r, D] <= 0.0:
                    fm[m, r, j] = 0.0
                    fe[m, r, j] = 0.0
                    continue
                if order != 3 or not ppm_material(fv[m, r, j], sgn, av[m], vf, rho_m, e_m, m,
                                                  r, D, NC, pv5, &fm[m, r, j], &fe[m, r, j]):
                    material_flux(order, fv[m, r, j], sgn, av[m], rho_m[m, r, U],
                                  rho_m[m, r, D], rho_m[m, r, A], e_m[m, r, U], e_m[m, r, D],
                                  e_m[m, r, A], vf[m, r, U] > 0.0 and vf[m, r, A] > 0.0,
                                  &fm[m, r, j], &fe[m, r, j])
                taken = other_face(fm, m, r, j, sgn)
                if taken > 0.0:
                    cap_to(&fm[m, r, j], &fe[m, r, j], rho_m[m, r, D] * av[m] - taken)
                mf[r, j] += fm[m, r, j]
                ef[r, j] += fe[m, r, j]
    # the cells: every material in grid form
    outer = cell_walk(prev, nm, rb0, rb1, NC, along, &inner)
    for a in range(outer):
        for b in range(inner):
            sweep_cell(along, rb0, a, b, first, vol, own, other, &r, &j, &pv, &vpost, &tot)
            for m in range(nm):
                grid_material(pv, vpost, 0.0, 0.0, 0.0, prev, vf, rho_m, e_m, fv, fm, fe, m, r,
                              j, &vm, &mm, &em)  # vf <- the volume for now; normalised below
                add_material(&tot, vm, mm, em)
            for m in range(nm):
                vf[m, r, j] = vf[m, r, j] / tot.v if tot.v > 0.0 else 0.0
                if tot.v > 0.0 and tot.v != vpost:  # keep the mass in the final volume
                    rho_m[m, r, j] *= tot.v / vpost
            rho[r, j] = tot.m / vpost
            e[r, j] = tot.e / tot.m if tot.m > 0.0 else 0.0


def ke_to_materials(double[:, ::1] dk, double[:, :, ::1] vf, double[:, :, ::1] rho_m,
                    double[:, :, ::1] e_m, double[:, ::1] e,
                    double[:, ::1] vol, int[::1] floor, int k0, int k1, int i0, int i1):
    """The remap's kinetic-energy defect (per unit node mass, see _remap.ke_to_cells) to the
    cells: the same specific energy to every material present, so the cell gets it
    mass-weighted. Where floor[m] (ideal gases: e >= 0 is physical; a three-term material's e
    may be negative), no negative share takes e_m below 0 (the cell's e is then the
    mass-weighted sum again); returns the energy that added."""
    cdef Py_ssize_t m, k, i, nm = vf.shape[0]
    cdef double de, dm, mm, msum, esum, added = 0.0
    cdef bint clipped
    with nogil:
        for k in range(k0, k1):
            for i in range(i0, i1):
                de = 0.25 * (dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1])
                clipped = False
                for m in range(nm):
                    if vf[m, k, i] > 0.0 and rho_m[m, k, i] > 0.0:  # not void
                        dm = floored(e_m[m, k, i], de) if floor[m] else de
                        if dm != de:
                            clipped = True
                            added += vf[m, k, i] * rho_m[m, k, i] * vol[k, i] * (dm - de)
                        e_m[m, k, i] += dm
                if not clipped:
                    e[k, i] += de
                    continue
                msum = 0.0
                esum = 0.0
                for m in range(nm):
                    if vf[m, k, i] > 0.0 and rho_m[m, k, i] > 0.0:
                        mm = vf[m, k, i] * rho_m[m, k, i]
                        msum += mm
                        esum += mm * e_m[m, k, i]
                e[k, i] = esum / msum if msum > 0.0 else 0.0
    return added
