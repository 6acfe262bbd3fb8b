# Marker-particle kernels (METHOD.md §2.2, §4, §5, §7, §8): the Lagrangian move with momentum
# correction, the monotonised sweep (splitting so that the volume particles carry across a face
# equals the scheme's volume flux), classical PIC, merging, cell values from particles.
#
# Particles are a struct of arrays: x, y (position), pk, pi (cell row and column, ghost-layer
# indices as the grid), mat, vol, rho, e, pid (id), lin (lineage: the original mother's id, or
# -1 for a particle that is nobody's daughter).
#
# The sweep works on "lines" (rows for the x sweep; the y sweep passes every grid array
# transposed and the particle arrays with the roles of x/y and pi/pk swapped), like
# _multi.advect_mm, whose concentration method it applies to the grid materials.

from libc.math cimport exp, fabs, pow
from cython.parallel cimport prange
from libc.stdlib cimport calloc, free, malloc

from mmpc._inline cimport (clamp, conc_class, conc_fill, conc_fill_class, cut, eos_p, floored,
                            material_flux, remnant_bounds, settle, swept_volume, walk)

cdef int MPM = 0
cdef int PIC = 1


def bucket(int[::1] pb, int[::1] pa, Py_ssize_t n, Py_ssize_t NC, int[::1] start,
           int[::1] order, int[::1] cursor):
    """Counting sort of particles by cell key pb * NC + pa: the particles of cell key c are
    order[start[c]:start[c+1]]. start and cursor have length lines * NC + 1."""
    cdef Py_ssize_t p, c, nk = start.shape[0] - 1
    with nogil:
        for c in range(nk + 1):
            start[c] = 0
        for p in range(n):
            start[pb[p] * NC + pa[p] + 1] += 1
        for c in range(nk):
            start[c + 1] += start[c]
        for c in range(nk + 1):
            cursor[c] = start[c]
        for p in range(n):
            c = pb[p] * NC + pa[p]
            order[cursor[c]] = p
            cursor[c] += 1


cdef struct Parts:
    double* s      # coordinate along the sweep
    double* o      # the other coordinate
    int* pa        # cell index along the sweep
    int* pb        # line index
    int* mat
    double* vol
    double* rho
    double* e
    long* pid
    long* lin
    double* h      # history variables: h[v * hs + p]
    Py_ssize_t nh
    Py_ssize_t hs
    int* key       # per new particle: the face that made it (for the order, see particle_sweep)
    int fkey       # the face being filled


cdef double NONE = -1e300  # "no value yet" of a max-combined history variable
# Relative round-off of volume sums: a split whose smaller part would be below SLIVER of the
# particle is not made (the particle goes whole), and what is left of a face's flux below
# SLIVER of it after a filling stage is round-off, not a volume to fill (it would make a
# daughter of ~1e-17 of a cell that merging cannot reach when alone in a cell). The volume
# mismatch, <= SLIVER of a flux, is absorbed by the cell update's normalisation (mass exact).
cdef double SLIVER = 1e-12
# a rough weight of a particle's work in a sweep against a cell's, for dividing the lines among
# threads (not tuned: it only balances the threads, the result does not depend on it)
cdef double PWEIGHT = 0.25


cdef inline double unfilled(double R, double F) noexcept nogil:
    """What is left of a face's flux F to fill: R, or 0 if it is only round-off of F."""
    return R if R > SLIVER * F else 0.0


cdef inline Py_ssize_t spawn(Parts P, Py_ssize_t src, Py_ssize_t n, double vol, int cell,
                             double pos, long* next_id) noexcept nogil:
    """A daughter of particle src: its state, volume vol, in cell `cell` of src's line at
    coordinate pos; lineage = the original mother's id."""
    P.s[n] = pos
    P.o[n] = P.o[src]
    P.pa[n] = cell
    P.pb[n] = P.pb[src]
    P.mat[n] = P.mat[src]
    P.vol[n] = vol
    P.rho[n] = P.rho[src]
    P.e[n] = P.e[src]
    P.pid[n] = next_id[0]
    next_id[0] += 1
    P.lin[n] = P.lin[src] if P.lin[src] >= 0 else P.pid[src]
    P.key[n] = P.fkey
    cdef Py_ssize_t v
    for v in range(P.nh):
        P.h[v * P.hs + n] = P.h[v * P.hs + src]  # a split copies the history to both parts
    return n + 1


cdef inline double take_nearest(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1,
                                int D, int A, int mats, double edge,
                                double need, double sgn, Py_ssize_t* n, long* next_id,
                                double* pmf, double* eflux) noexcept nogil:
    """Fill `need` volume by splitting D's particles that have not crossed, nearest to the
    face first, of the materials whose bits are set in mats; daughters go to A on the face; a
    particle smaller than what is left goes over whole. Returns the volume still missing."""
    cdef Py_ssize_t q, best
    cdef double d, dbest, v
    while need > 0.0:
        best = -1
        dbest = 1e300
        for q in range(b0, b1):
            if P.pa[order[q]] != D or P.vol[order[q]] <= 0.0:
                continue
            if not (mats >> P.mat[order[q]]) & 1:
                continue
            d = fabs(P.s[order[q]] - edge)
            if d < dbest:
                dbest = d
                best = order[q]
        if best < 0:
            break
        if P.vol[best] <= need * (1.0 + SLIVER):
            v = P.vol[best]
            P.pa[best] = A
            P.s[best] = edge
        else:
            v = need
            P.vol[best] -= v
            n[0] = spawn(P, best, n[0], v, A, edge, next_id)
        pmf[P.mat[best]] += sgn * P.rho[best] * v
        eflux[0] += sgn * P.rho[best] * v * P.e[best]
        need -= v
    return need if need > 0.0 else 0.0


cdef inline double cross_fill(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1, int D,
                              int A, int mat_only, int* onp, double edge, double need,
                              double sgn, bint split, Py_ssize_t* n, long* next_id,
                              double* pmf, double* eflux, int band_A) noexcept nogil:
    """D's particles beyond the face (of material mat_only, or any particle material if < 0)
    fill `need`: if they carry more and `split`, every one splits in proportion, the mother
    going over and the daughter staying on the face in D (δV < 0); otherwise they go over whole.
    Returns the volume still missing (0 if they covered it; never below 0)."""
    cdef Py_ssize_t q, p
    cdef double S = 0.0, ratio = 1.0, vm, vd
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] == D and P.vol[p] > 0.0 and (mat_only < 0 and onp[P.mat[p]]
                                                 or P.mat[p] == mat_only) and \
                ((sgn > 0.0 and P.s[p] > edge) or (sgn < 0.0 and P.s[p] < edge)):
            S += P.vol[p]
    if S <= 0.0 or need <= 0.0:
        return need
    if split and S > need:
        ratio = need / S
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] == D and P.vol[p] > 0.0 and (mat_only < 0 and onp[P.mat[p]]
                                                 or P.mat[p] == mat_only) and \
                ((sgn > 0.0 and P.s[p] > edge) or (sgn < 0.0 and P.s[p] < edge)):
            vm = P.vol[p] * ratio
            vd = P.vol[p] - vm
            if vd < SLIVER * P.vol[p]:
                vm = P.vol[p]
                vd = 0.0
            if vd > 0.0:
                n[0] = spawn(P, p, n[0], vd, D, edge, next_id)
                if not (band_A >> P.mat[p]) & 1:
                    # the mother goes into the grid form over there (conflict (a)): what is
                    # left here is an ordinary particle, not a daughter
                    P.lin[n[0] - 1] = -1
            P.vol[p] = vm
            P.pa[p] = A
            pmf[P.mat[p]] += sgn * P.rho[p] * vm
            eflux[0] += sgn * P.rho[p] * vm * P.e[p]
    if S >= need:
        return 0.0
    return need - S


def particle_sweep(bint first, int order, int method, double[:, :, :] vf,
                   double[:, :, :] rho_m, double[:, :, :] e_m, double[:, :] own,
                   double[:, :] other, double[:, :] vol, double[:, :] mf, double[:, :] ef,
                   double[:, :, :] fv, double[:, :, :] fm, double[:, :, :] fe,
                   double[:, :] rho, double[:, :] e, int[::1] is_pmat,
                   double[::1] ps, double[::1] po, int[::1] pa, int[::1] pb, int[::1] pmat,
                   double[::1] pvol, double[::1] prho, double[::1] pe, long[::1] pid,
                   long[::1] plin, Py_ssize_t n, long next_id, double[::1] edges,
                   int[::1] start, int[::1] border, int[::1] cursor, int[:, :] has_p,
                   double[:, :, :] pV, double[:, :, :] pM, double[:, :, :] pE,
                   double[:, ::1] avail, int[:, ::1] cls, int[:, ::1] onp, double[::1] ocent,
                   int[:, :] pband, double[:, :, :] pfm, double[:, ::1] pmf, int r0, int r1,
                   double[:, ::1] ph, double[:, :, :, :] hg, double[:, :, :, :] hf,
                   double[:, :, :, :] hp, int[::1] hmax, int ng, double[:, :, ::1] prev,
                   double front_far):
    """One directional sweep with particles, on lines [r0, r1).

    Per face, with the donor D's content at the start of the sweep (METHOD.md §4, §5):
    MPM: crossing particles fill the flux; if they carry more, every crossing particle splits
    (mother over, daughter on the face in D); if less, the particle material the acceptor is
    pure in fills first by splitting D's particles nearest the face (the priority rule), then
    D's grid materials by the concentration method, then D's other particles by splitting.
    PIC: crossing particles go over whole; grid materials fill what is left (never below 0);
    after the sweep the particle materials take the volume the grid materials leave.
    Grid materials and particle materials in cells without particles go by _multi's rules.
    Returns (n, next_id): the particle count and the next free id after the splits.
    has_p (lines, NC): work; pV, pM, pE (nmat, lines, NC): particle volume, mass, energy sums.
    ocent: the cell-centre coordinate across the sweep, per line (for particles created from
    grid-form inflow). pband (lines, NC): bit m set where material m lives on particles this
    step (everywhere under coverage "all", the interface band under "band"). Particles that
    end in a cell without the bit are deleted into the grid form there (conflict (a) of §6);
    a daughter left behind by a split towards such a cell is an ordinary particle.
    pfm (nmat, lines, NC+1): out, the particle mass flux per material and face (for the
    books). avail, cls, onp, pmf (blocks, >= nmat): work, one row per block of lines; the lines
    are cut into that many blocks (by their cells and particles, balanced_cuts), each run on a
    thread, making its particles in its own range of the arrays; they are compacted and put in
    line order after (reorder_new), so the result does not depend on the blocks. The arrays
    need room for 2 n + (3 + nmat) faces particles (checked).
    History (mmpc.history): ph (nh, capacity) the particles' values; hg (nh, nmat, lines, NC)
    the grid copy, advected here where a particle material is in grid form (interior cells, ng
    ghost layers) with the material's mass fluxes, combined by max where hmax[v] else
    mass-weighted; particles deleted into the grid form give it theirs, particles created from
    grid-form inflow take the donor's. hf (nh, nmat, lines, NC+1), hp (nh, nmat, lines, NC): work.
    prev (3, nmat, lines): work (a grid-form material's old state in the previous cell of each
    line, for the bounds of a round-off remnant, see _inline.settle).
    front_far (Particles.front_far): where D also holds grid materials, a particle material in A
    with less than this fraction of itself on D's far side lies towards A and fills the flux
    before D's grid materials that A lacks (the concentration method's order); otherwise the
    paper's order holds (grid materials first) -- on both sides of D, where it lies in D is
    unknown. bench/merging.py measures the choice.
    """
    cdef Py_ssize_t nm = vf.shape[0], NL = vf.shape[1], NC = vf.shape[2]
    cdef Py_ssize_t r, j, m, p
    cdef double scale
    cdef long nid = next_id
    cdef Py_ssize_t nn = n, nh = ph.shape[0], v
    cdef double hval
    cdef Py_ssize_t outer, inner, a, b
    # lines are independent: walk them in memory order (the y sweep's transposed arrays are
    # contiguous across lines, so there faces and cells go line-interleaved); the particles a
    # sweep makes are then put in line-by-line order (reorder_new), so the result does not
    # depend on the walk
    cdef bint along = vf.strides[2] <= vf.strides[1]
    cdef Py_ssize_t blk, nb = avail.shape[0]
    cdef int failed = 0
    if nb > r1 - r0:
        nb = r1 - r0
    if nb < 1:
        nb = 1
    if 2 * n + (3 + nm) * (r1 - r0) * (NC + 1) > pvol.shape[0]:
        raise ValueError("particle_sweep: the particle arrays have no room for a sweep's splits "
                         "(Particles.ensure)")
    cdef int* keys = <int*> malloc(pvol.shape[0] * sizeof(int))
    cdef Py_ssize_t* base = <Py_ssize_t*> malloc((nb + 1) * sizeof(Py_ssize_t))
    cdef Py_ssize_t* end = <Py_ssize_t*> malloc(nb * sizeof(Py_ssize_t))
    cdef Py_ssize_t* cuts = <Py_ssize_t*> malloc((nb + 1) * sizeof(Py_ssize_t))
    if keys == NULL or base == NULL or end == NULL or cuts == NULL:
        free(keys); free(base); free(end); free(cuts)
        raise MemoryError()
    cdef Parts P
    P.key = keys
    P.s = &ps[0]; P.o = &po[0]; P.pa = &pa[0]; P.pb = &pb[0]; P.mat = &pmat[0]
    P.vol = &pvol[0]; P.rho = &prho[0]; P.e = &pe[0]; P.pid = &pid[0]; P.lin = &plin[0]
    P.nh = nh
    P.hs = ph.shape[1]
    P.h = &ph[0, 0] if nh > 0 else NULL
    bucket(pb, pa, n, NC, start, border, cursor)
    with nogil:
        # which cells hold particles of which material (start of the sweep)
        outer = NL if along else NC
        inner = NC if along else NL
        for a in range(outer):
            for b in range(inner):
                if along:
                    has_p[a, b] = 0
                else:
                    has_p[b, a] = 0
        for p in range(n):
            has_p[pb[p], pa[p]] |= (1 << pmat[p])
        # the faces, a block of lines per thread, each making its particles in its own range
        balanced_cuts(start, NC, r0, r1, nb, cuts)
        base[0] = n
        for blk in range(nb):
            a = cuts[blk]
            b = cuts[blk + 1]
            base[blk + 1] = (base[blk] + start[b * NC] - start[a * NC]
                             + (3 + nm) * (b - a) * (NC + 1))
        if nb == 1:
            end[0] = _faces(P, first, order, method, vf, rho_m, e_m, own, other, vol, mf, ef,
                            fv, fm, fe, is_pmat, ps, pa, pvol, edges, start, border, has_p,
                            ocent, pband, pfm, hg, hf, hmax, r0, r1, n, next_id, &avail[0, 0],
                            &cls[0, 0], &onp[0, 0], &pmf[0, 0], front_far, along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                end[blk] = _faces(P, first, order, method, vf, rho_m, e_m, own, other, vol,
                                  mf, ef, fv, fm, fe, is_pmat, ps, pa, pvol, edges, start,
                                  border, has_p, ocent, pband, pfm, hg, hf, hmax,
                                  cuts[blk], cuts[blk + 1], base[blk],
                                  next_id + base[blk] - n, &avail[blk, 0], &cls[blk, 0],
                                  &onp[blk, 0], &pmf[blk, 0], front_far, along)
        nn = n
        for blk in range(nb):
            _move(P, base[blk], nn, end[blk] - base[blk])
            nn += end[blk] - base[blk]
        if nn > n and (nb > 1 or not along):
            failed = reorder_new(P, n, nn, next_id, NL * (NC + 1))
        nid = next_id + (nn - n)
        # particle sums per cell after the sweep
        outer = NL if along else NC
        inner = NC if along else NL
        for m in range(nm):
            for a in range(outer):
                for b in range(inner):
                    walk(along, 0, a, b, &r, &j)
                    pV[m, r, j] = 0.0
                    pM[m, r, j] = 0.0
                    pE[m, r, j] = 0.0
                    for v in range(nh):
                        hp[v, m, r, j] = NONE if hmax[v] else 0.0
        for p in range(nn):
            if pvol[p] <= 0.0:
                continue
            pV[pmat[p], pb[p], pa[p]] += pvol[p]
            pM[pmat[p], pb[p], pa[p]] += prho[p] * pvol[p]
            pE[pmat[p], pb[p], pa[p]] += prho[p] * pvol[p] * pe[p]
            for v in range(nh):
                hval = P.h[v * P.hs + p]
                if hmax[v]:
                    if hval > hp[v, pmat[p], pb[p], pa[p]]:
                        hp[v, pmat[p], pb[p], pa[p]] = hval
                else:
                    hp[v, pmat[p], pb[p], pa[p]] += prho[p] * pvol[p] * hval
        # cell update (line-parallel only along rows: across lines, the y sweep, two threads
        # took as long as one for it, measured; its faces do gain)
        if nb == 1 or not along:
            _cells(first, method, vf, rho_m, e_m, own, other, vol, fv, fm, fe, rho, e, is_pmat,
                   has_p, pV, pM, pE, pband, hg, hf, hp, hmax, prev, r0, r1, ng, along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                _cells(first, method, vf, rho_m, e_m, own, other, vol, fv, fm, fe, rho, e,
                       is_pmat, has_p, pV, pM, pE, pband, hg, hf, hp, hmax, prev,
                       cut(r0, r1, blk, nb), cut(r0, r1, blk + 1, nb), ng, along)
        # each particle's volume (and density) follow its cell's material volume: a round-off
        # correction under MPM, the whole point of the rule under PIC
        for p in range(nn):
            if pvol[p] > 0.0 and pV[pmat[p], pb[p], pa[p]] != 0.0:
                scale = pE[pmat[p], pb[p], pa[p]]
                pvol[p] *= scale
                if scale > 0.0:
                    prho[p] /= scale
    free(keys)
    free(base)
    free(end)
    free(cuts)
    if failed:
        raise MemoryError("particle_sweep: no memory to put the new particles in line order")
    return nn, nid


cdef void balanced_cuts(int[::1] start, Py_ssize_t NC, Py_ssize_t r0, Py_ssize_t r1,
                        Py_ssize_t nb, Py_ssize_t* cuts) noexcept nogil:
    """Cut the lines [r0, r1) into nb blocks of about equal work (a line costs its cells plus
    PWEIGHT a particle; the particles are where a blast or a body is, not spread evenly), at
    multiples of 8 lines from r0 (where lines are adjacent in memory, two threads never write
    one cache line). cuts[0] = r0, cuts[nb] = r1."""
    cdef Py_ssize_t r, blk = 1, c
    cdef double total = 0.0, acc = 0.0
    for r in range(r0, r1):
        total += NC + PWEIGHT * (start[(r + 1) * NC] - start[r * NC])
    cuts[0] = r0
    for r in range(r0, r1):
        if blk >= nb:
            break
        acc += NC + PWEIGHT * (start[(r + 1) * NC] - start[r * NC])
        if acc >= total * blk / nb:
            c = r + 1 - r0
            c = c - c % 8
            cuts[blk] = r0 + c if r0 + c > cuts[blk - 1] else cuts[blk - 1]
            blk += 1
    while blk < nb:
        cuts[blk] = cuts[blk - 1]
        blk += 1
    cuts[nb] = r1


cdef Py_ssize_t _faces(Parts P, bint first, int order, int method,
                       double[:, :, :] vf, double[:, :, :] rho_m, double[:, :, :] e_m,
                       double[:, :] own, double[:, :] other, double[:, :] vol, double[:, :] mf,
                       double[:, :] ef, double[:, :, :] fv, double[:, :, :] fm,
                       double[:, :, :] fe, int[::1] is_pmat, double[::1] ps, int[::1] pa,
                       double[::1] pvol, double[::1] edges, int[::1] start, int[::1] border,
                       int[:, :] has_p, double[::1] ocent, int[:, :] pband, double[:, :, :] pfm,
                       double[:, :, :, :] hg, double[:, :, :, :] hf, int[::1] hmax,
                       Py_ssize_t r0, Py_ssize_t r1, Py_ssize_t nn, long nid, double* avail,
                       int* cls, int* onp, double* pmf, double front_far,
                       bint along) noexcept nogil:
    """particle_sweep's faces on the lines [r0, r1) (one block of lines; avail, cls, onp, pmf its
    work): the fluxes, and the particles moved, split and made (from index nn on, with ids from
    nid). Returns the index after the last particle made."""
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], nh = P.nh
    cdef Py_ssize_t r, j, m, q, b0, b1, p, c, v, outer, inner, a, b
    cdef int D, A, U, prio, front, gridD
    cdef double f, F, sgn, edge, pvD, Sp, R, take
    cdef double pflux_e
    cdef double bnd[4]
    outer = r1 - r0 if along else NC + 1
    inner = NC + 1 if along else r1 - r0
    for a in range(outer):
        for b in range(inner):
            walk(along, r0, a, b, &r, &j)
            P.fkey = <int>(r * (NC + 1) + j)
            f = own[r, j]
            mf[r, j] = 0.0
            ef[r, j] = 0.0
            for m in range(nm):
                fv[m, r, j] = 0.0
                fm[m, r, j] = 0.0
                fe[m, r, j] = 0.0
                if is_pmat[m]:
                    for v in range(nh):
                        hf[v, m, r, j] = NONE if hmax[v] else 0.0
            if f > 0.0:
                D = <int>clamp(j - 1, NC); A = <int>clamp(j, NC); U = <int>clamp(j - 2, NC)
                sgn = 1.0
            else:
                D = <int>clamp(j, NC); A = <int>clamp(j - 1, NC); U = <int>clamp(j + 1, NC)
                sgn = -1.0
            edge = edges[j]
            F = fabs(f)
            b0 = start[r * NC + D]
            b1 = start[r * NC + D + 1]
            # materials on particles in D
            for m in range(nm):
                onp[m] = 1 if (has_p[r, D] >> m) & 1 else 0
            # particles beyond the face: those of D cross towards A (if there is a flux);
            # those of the other side, or any with no flux, are held on the face
            Sp = 0.0
            for q in range(start[r * NC + D], start[r * NC + D + 1]):
                p = border[q]
                if pa[p] == D and ((sgn > 0.0 and ps[p] > edge) or
                                   (sgn < 0.0 and ps[p] < edge)):
                    if f != 0.0:
                        Sp += pvol[p]
                    else:
                        ps[p] = edge
            if A != D:
                for q in range(start[r * NC + A], start[r * NC + A + 1]):
                    p = border[q]
                    if pa[p] == A and ((sgn > 0.0 and ps[p] < edge) or
                                       (sgn < 0.0 and ps[p] > edge)):
                        ps[p] = edge
            if F == 0.0:
                continue
            for m in range(nm):
                pmf[m] = 0.0
            pflux_e = 0.0
            R = F
            pvD = swept_volume(first, vol, own, other, r, D)
            for m in range(nm):
                avail[m] = vf[m, r, D] * pvD
                cls[m] = -1 if onp[m] else conc_class(vf[m, r, D], vf[m, r, A], vf[m, r, U])
            if method == PIC:
                # crossing particles go over whole; grid materials fill what is left
                R = cross_fill(P, border, b0, b1, D, A, -1, onp, edge, R, sgn, 0, &nn,
                               &nid, &pmf[0], &pflux_e, pband[r, A])
                R = unfilled(R, F)
            else:
                # the priority rule: the acceptor is pure in a material the (mixed) donor
                # holds and its far side does not: that material lies against the face and
                # goes first (its crossing particles, then those nearest the face)
                prio = -1
                for m in range(nm):
                    if vf[m, r, A] >= 1.0 - 1e-12 and 0.0 < vf[m, r, D] < 1.0 - 1e-12 \
                            and vf[m, r, U] <= 0.0:
                        prio = <int>m
                if prio >= 0 and onp[prio]:
                    R = cross_fill(P, border, b0, b1, D, A, prio, onp, edge, R, sgn, 1,
                                   &nn, &nid, &pmf[0], &pflux_e, pband[r, A])
                    R = unfilled(R, F)
                    R = take_nearest(P, border, b0, b1, D, A, 1 << prio, edge, R, sgn,
                                     &nn, &nid, &pmf[0], &pflux_e)
                elif prio >= 0 and cls[prio] >= 0:
                    take = R if R < avail[prio] else avail[prio]
                    fv[prio, r, j] = sgn * take
                    avail[prio] -= take
                    R -= take
                # then every crossing particle; split them all if they carry too much
                R = unfilled(R, F)
                R = cross_fill(P, border, b0, b1, D, A, -1, onp, edge, R, sgn, 1, &nn, &nid,
                               &pmf[0], &pflux_e, pband[r, A])
                R = unfilled(R, F)
            # grid materials of D (and particle materials D holds without particles) by the
            # concentration method; under MPM D's particle materials take their place in its
            # classes, after the grid materials of the same class, split nearest the face
            # (front: in A, and less than half of it on D's far side -- it lies towards A;
            # the rest goes after all grid materials, the paper's order). Between particle
            # materials alone the positions decide: nearest the face first (below).
            if method == MPM:
                front = 0
                gridD = 0  # D holds a grid material (cls >= 0): interleave by class
                for m in range(nm):
                    if cls[m] >= 0:
                        gridD = 1
                    elif onp[m] and vf[m, r, A] > 0.0 and vf[m, r, U] < front_far:
                        front |= 1 << m
                for c in range(4):
                    R = conc_fill_class(&avail[0], &cls[0], nm, <int>c, R, sgn, fv, r, j)
                    R = unfilled(R, F)
                    if c == 1 and gridD and front and R > 0.0:
                        R = take_nearest(P, border, b0, b1, D, A, front, edge, R, sgn, &nn,
                                         &nid, &pmf[0], &pflux_e)
            else:
                R = conc_fill(&avail[0], &cls[0], nm, R, sgn, fv, r, j)
            for m in range(nm):
                if fv[m, r, j] == 0.0 or rho_m[m, r, D] <= 0.0:
                    continue
                material_flux(order, fv[m, r, j], sgn, vf[m, r, D] * pvD, rho_m[m, r, U],
                              rho_m[m, r, D], rho_m[m, r, A], e_m[m, r, U], e_m[m, r, D],
                              e_m[m, r, A], vf[m, r, U] > 0.0 and vf[m, r, A] > 0.0,
                              &fm[m, r, j], &fe[m, r, j])
                mf[r, j] += fm[m, r, j]
                ef[r, j] += fe[m, r, j]
                if is_pmat[m] and fm[m, r, j] != 0.0:
                    for v in range(nh):
                        hf[v, m, r, j] = (hg[v, m, r, D] if hmax[v]
                                          else fm[m, r, j] * hg[v, m, r, D])
                if is_pmat[m] and (pband[r, A] >> m) & 1 and fm[m, r, j] != 0.0:
                    # conflict (b) (§6): grid-form material entering a cell where it is on
                    # particles becomes a particle there, with the flux's volume and the
                    # donor's state, on the face (merged later by the §7 rules)
                    P.s[nn] = edge
                    P.o[nn] = ocent[r]
                    P.pa[nn] = A
                    P.pb[nn] = <int>r
                    P.mat[nn] = <int>m
                    P.vol[nn] = fabs(fv[m, r, j])
                    P.rho[nn] = fm[m, r, j] / fv[m, r, j]
                    P.e[nn] = fe[m, r, j] / fm[m, r, j]
                    P.pid[nn] = nid
                    P.lin[nn] = -1
                    P.key[nn] = P.fkey
                    for v in range(nh):
                        P.h[v * P.hs + nn] = hg[v, m, r, D]
                    nid += 1
                    nn += 1
            R = unfilled(R, F)
            if R > 0.0 and method == MPM:
                # still short: split D's particles nearest the face (any material)
                R = take_nearest(P, border, b0, b1, D, A, has_p[r, D], edge, R, sgn, &nn, &nid,
                                 &pmf[0], &pflux_e)
            for m in range(nm):
                pfm[m, r, j] = pmf[m]
                mf[r, j] += pmf[m]
            ef[r, j] += pflux_e
    return nn


cdef void _cells(bint first, int method,
                 double[:, :, :] vf, double[:, :, :] rho_m, double[:, :, :] e_m, double[:, :] own,
                 double[:, :] other, double[:, :] vol, double[:, :, :] fv, double[:, :, :] fm,
                 double[:, :, :] fe, double[:, :] rho, double[:, :] e, int[::1] is_pmat,
                 int[:, :] has_p, double[:, :, :] pV, double[:, :, :] pM, double[:, :, :] pE,
                 int[:, :] pband, double[:, :, :, :] hg, double[:, :, :, :] hf,
                 double[:, :, :, :] hp, int[::1] hmax, double[:, :, ::1] prev,
                 Py_ssize_t r0, Py_ssize_t r1, int ng, bint along) noexcept nogil:
    """particle_sweep's cell update on the lines [r0, r1) (one block of lines)."""
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], nh = hg.shape[0]
    cdef Py_ssize_t r, j, m, outer, inner, a, b
    cdef double pv, vpost, ratio, take
    cdef double vsum, msum, esum, vmm, mmm, emm, vgrid, vpart, scale
    cdef double M0, V0, thv, thm, rn, en, vf_old, rho_old, e_old
    cdef double bnd[4]
    # cell update
    for r in range(r0, r1):
        for m in range(nm):
            prev[0, m, r] = 0.0
    outer = r1 - r0 if along else NC
    inner = NC if along else r1 - r0
    for a in range(outer):
        for b in range(inner):
            walk(along, r0, a, b, &r, &j)
            pv = swept_volume(first, vol, own, other, r, j)
            vpost = pv + own[r, j] - own[r, j + 1]
            vsum = 0.0
            msum = 0.0
            esum = 0.0
            vgrid = 0.0
            vpart = 0.0
            for m in range(nm):
                vf_old = vf[m, r, j]
                rho_old = rho_m[m, r, j]
                e_old = e_m[m, r, j]
                if is_pmat[m] and (pband[r, j] >> m) & 1:
                    # on particles here: the particles' sums (§8)
                    vmm = pV[m, r, j]
                    mmm = pM[m, r, j]
                    emm = pE[m, r, j]
                    vpart += vmm
                    if vmm > 0.0 and mmm > 0.0:
                        rho_m[m, r, j] = mmm / vmm
                        e_m[m, r, j] = emm / mmm
                    else:
                        rho_m[m, r, j] = 0.0
                        e_m[m, r, j] = 0.0
                else:
                    V0 = vf[m, r, j] * pv
                    M0 = rho_m[m, r, j] * V0
                    vmm = V0 + fv[m, r, j] - fv[m, r, j + 1]
                    mmm = M0 + fm[m, r, j] - fm[m, r, j + 1]
                    emm = M0 * e_m[m, r, j] + fe[m, r, j] - fe[m, r, j + 1]
                    thv = fabs(fv[m, r, j]) + fabs(fv[m, r, j + 1])
                    thm = fabs(fm[m, r, j]) + fabs(fm[m, r, j + 1])
                    if pV[m, r, j] > 0.0:
                        # conflict (a): particles that came over are deleted into the grid
                        vmm += pV[m, r, j]
                        mmm += pM[m, r, j]
                        emm += pE[m, r, j]
                        thv += pV[m, r, j]
                        thm += pM[m, r, j]
                        pV[m, r, j] = -1.0  # mark: these particles go
                    if is_pmat[m] and ng <= j < NC - ng and mmm > 0.0:
                        _grid_history(hg, hf, hp, hmax, nh, m, r, j, M0, mmm,
                                      fm[m, r, j] > 0.0, fm[m, r, j + 1] < 0.0,
                                      pV[m, r, j] < 0.0)
                    remnant_bounds(bnd, prev, vf, rho_m, e_m, m, r, j)
                    settle(V0, M0, thv, thm, vpost, &vmm, &mmm, &emm, bnd, &rn, &en)
                    rho_m[m, r, j] = rn
                    e_m[m, r, j] = en
                    vgrid += vmm
                prev[0, m, r] = vf_old
                prev[1, m, r] = rho_old
                prev[2, m, r] = e_old
                vf[m, r, j] = vmm
                vsum += vmm
                if mmm > 0.0:
                    msum += mmm
                    esum += emm
            if method == PIC and vpart > 0.0:
                # the particle materials take the volume the grid materials leave
                if vpost - vgrid < 1e-6 * vpost:
                    scale = (1.0 - 1e-6) * vpost / vgrid if vgrid > 0.0 else 1.0
                    for m in range(nm):
                        if not (pV[m, r, j] > 0.0 or (has_p[r, j] >> m) & 1):
                            vf[m, r, j] *= scale
                    vgrid = vgrid * scale
                scale = (vpost - vgrid) / vpart
                for m in range(nm):
                    if pV[m, r, j] > 0.0:
                        vf[m, r, j] *= scale
                vsum = vpost
            for m in range(nm):
                vf[m, r, j] = vf[m, r, j] / vsum if vsum > 0.0 else 0.0
                # the density that keeps the material's mass in its final volume
                vmm = vf[m, r, j] * vpost
                if pV[m, r, j] > 0.0:
                    rho_m[m, r, j] = pM[m, r, j] / vmm if vmm > 0.0 else 0.0
                    pE[m, r, j] = vmm / pV[m, r, j]  # from here on: particle volume ratio
                elif pV[m, r, j] < 0.0:
                    pE[m, r, j] = 0.0  # deleted into the grid form
                elif vmm > 0.0 and vsum != vpost:
                    rho_m[m, r, j] *= vsum / vpost
            rho[r, j] = msum / vpost
            e[r, j] = esum / msum if msum > 0.0 else 0.0


cdef void _move(Parts P, Py_ssize_t src, Py_ssize_t dst, Py_ssize_t cnt) noexcept nogil:
    """Particles [src, src + cnt) to [dst, dst + cnt), dst <= src (all fields, history, keys)."""
    cdef Py_ssize_t q, v
    if dst == src:
        return
    for q in range(cnt):
        P.s[dst + q] = P.s[src + q]
        P.o[dst + q] = P.o[src + q]
        P.pa[dst + q] = P.pa[src + q]
        P.pb[dst + q] = P.pb[src + q]
        P.mat[dst + q] = P.mat[src + q]
        P.vol[dst + q] = P.vol[src + q]
        P.rho[dst + q] = P.rho[src + q]
        P.e[dst + q] = P.e[src + q]
        P.pid[dst + q] = P.pid[src + q]
        P.lin[dst + q] = P.lin[src + q]
        P.key[dst + q] = P.key[src + q]
        for v in range(P.nh):
            P.h[v * P.hs + dst + q] = P.h[v * P.hs + src + q]


cdef int reorder_new(Parts P, Py_ssize_t n, Py_ssize_t nn, long next_id,
                     Py_ssize_t nkeys) noexcept nogil:
    """Put the particles [n, nn) a sweep made in the order of their faces' keys (stable: in
    the order each face made them) and number them from next_id in that order: the order and
    ids a line-by-line walk gives. Returns -1 if out of memory (nothing changed)."""
    cdef Py_ssize_t k, p, q, cnt = nn - n, v
    cdef int* start = <int*> calloc(nkeys + 1, sizeof(int))
    cdef int* dest = <int*> malloc(cnt * sizeof(int))
    cdef void* tmp = malloc(cnt * sizeof(double))  # room for one field of any of the types
    if start == NULL or dest == NULL or tmp == NULL:
        free(start); free(dest); free(tmp)
        return -1
    for p in range(n, nn):
        start[P.key[p] + 1] += 1
    for k in range(nkeys):
        start[k + 1] += start[k]
    for p in range(n, nn):
        dest[p - n] = start[P.key[p]]
        start[P.key[p]] += 1
    _permute(P.s + n, cnt, dest, <double*> tmp)
    _permute(P.o + n, cnt, dest, <double*> tmp)
    _permute(P.vol + n, cnt, dest, <double*> tmp)
    _permute(P.rho + n, cnt, dest, <double*> tmp)
    _permute(P.e + n, cnt, dest, <double*> tmp)
    for v in range(P.nh):
        _permute(P.h + v * P.hs + n, cnt, dest, <double*> tmp)
    _permute(P.pa + n, cnt, dest, <int*> tmp)
    _permute(P.pb + n, cnt, dest, <int*> tmp)
    _permute(P.mat + n, cnt, dest, <int*> tmp)
    _permute(P.lin + n, cnt, dest, <long*> tmp)
    for q in range(cnt):
        P.pid[n + q] = next_id + q
    free(start); free(dest); free(tmp)
    return 0


ctypedef fused field_t:
    int
    long
    double


cdef inline void _permute(field_t* a, Py_ssize_t cnt, int* dest, field_t* t) noexcept nogil:
    """a[dest[q]] = a[q] for q < cnt, through the work t (cnt values)."""
    cdef Py_ssize_t q
    for q in range(cnt):
        t[dest[q]] = a[q]
    for q in range(cnt):
        a[q] = t[q]


cdef inline void _grid_history(double[:, :, :, :] hg, double[:, :, :, :] hf,
                               double[:, :, :, :] hp, int[::1] hmax, Py_ssize_t nh,
                               Py_ssize_t m, Py_ssize_t r, Py_ssize_t j, double M0, double M1,
                               bint in_left, bint in_right, bint deleted) noexcept nogil:
    """The grid copy of material m's history in cell (r, j) after the sweep: mass-weighted
    (the old content M0, the face fluxes, the particles deleted into it; new mass M1) or the
    max over what the cell kept and what came in."""
    cdef Py_ssize_t v
    cdef double val
    for v in range(nh):
        if hmax[v]:
            val = hg[v, m, r, j] if M0 > 0.0 else NONE
            if in_left and hf[v, m, r, j] > val:
                val = hf[v, m, r, j]
            if in_right and hf[v, m, r, j + 1] > val:
                val = hf[v, m, r, j + 1]
            if deleted and hp[v, m, r, j] > val:
                val = hp[v, m, r, j]
            if val > NONE:
                hg[v, m, r, j] = val
        else:
            val = hg[v, m, r, j] * M0 + hf[v, m, r, j] - hf[v, m, r, j + 1]
            if deleted:
                val += hp[v, m, r, j]
            hg[v, m, r, j] = val / M1


def history(int[::1] codes, double[:, ::1] ph, Py_ssize_t n, int[::1] mat, double[::1] rho,
            double[::1] e, int[::1] pk, int[::1] pi, double[:, ::1] eosp, double[:, ::1] pcell,
            double dt, double k, double pref, double mexp):
    """The Lagrangian update of the particles' history variables (codes: mmpc.history) from
    each particle's own state after the Lagrangian stage (pcell: the cell pressure)."""
    cdef Py_ssize_t v, p
    with nogil:
        for v in range(codes.shape[0]):
            for p in range(n):
                _update(codes[v], &ph[v, p], rho[p], e[p], eosp[mat[p], 0], eosp[mat[p], 1],
                        eosp[mat[p], 2], eosp[mat[p], 3], pcell[pk[p], pi[p]], dt, k, pref,
                        mexp)


def history_grid(int[::1] codes, double[:, :, :, ::1] hg, double[:, :, ::1] vf,
                 double[:, :, ::1] rho_m, double[:, :, ::1] e_m, double[:, ::1] eosp,
                 double[:, ::1] pcell, int[:, ::1] pband, int[::1] is_pmat, double dt,
                 double k, double pref, double mexp, int k0, int k1, int i0, int i1):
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
                                dt, k, pref, mexp)


cdef inline void _update(int code, double* h, double rho, double e, double gam, double rho0,
                         double c0, double nexp, double pc, double dt, double k, double pref,
                         double mexp) noexcept nogil:
    cdef double pr
    if code == 0:
        pr = eos_p(rho, e, gam, rho0, c0, nexp)
        if pr > h[0]:
            h[0] = pr
    elif code == 1:
        if rho > h[0]:
            h[0] = rho
    elif code == 2:
        # d lambda/dt = k (1 - lambda) (P / P_ref)^m, exact for P held over the step
        pr = eos_p(rho, e, gam, rho0, c0, nexp)
        if pr > 0.0 and k > 0.0:
            h[0] = 1.0 - (1.0 - h[0]) * exp(-k * pow(pr / pref, mexp) * dt)
    elif code == 3:
        if pc > h[0]:
            h[0] = pc
    # codes 4, 5 (origin): labels, unchanged


def move(double dt, double[::1] x, double[::1] y, int[::1] pk, int[::1] pi, double[::1] vol,
         double[::1] rho, Py_ssize_t n, double[:, ::1] ux0, double[:, ::1] uy0,
         double[:, ::1] ux1, double[:, ::1] uy1, double[::1] xn, double[::1] yn,
         double[::1] upx, double[::1] upy, double[:, ::1] M, double[:, ::1] Px,
         double[:, ::1] Py, double lam_lo, double lam_hi, bint correct):
    """Lagrangian move (§2.2): bilinear time-centred node velocity at each particle, then the
    per-cell momentum correction lambda = P_cell / P_particles (P_cell = mean corner velocity x
    particle mass), skipped (lambda = 1) where |P_particles| is ~0 or lambda is outside
    [lam_lo, lam_hi]. Particles keep their cell (the sweeps move them between cells).
    upx, upy: work (capacity); M, Px, Py: cell-shaped work."""
    cdef Py_ssize_t p, k, i
    cdef double s, t, m, pcx, pcy, lx, ly, ub, um
    with nogil:
        for p in range(n):
            k = pk[p]
            i = pi[p]
            M[k, i] = 0.0
            Px[k, i] = 0.0
            Py[k, i] = 0.0
        for p in range(n):
            k = pk[p]
            i = pi[p]
            s = (x[p] - xn[i]) / (xn[i + 1] - xn[i])
            t = (y[p] - yn[k]) / (yn[k + 1] - yn[k])
            upx[p] = 0.5 * ((1 - s) * (1 - t) * (ux0[k, i] + ux1[k, i])
                            + s * (1 - t) * (ux0[k, i + 1] + ux1[k, i + 1])
                            + (1 - s) * t * (ux0[k + 1, i] + ux1[k + 1, i])
                            + s * t * (ux0[k + 1, i + 1] + ux1[k + 1, i + 1]))
            upy[p] = 0.5 * ((1 - s) * (1 - t) * (uy0[k, i] + uy1[k, i])
                            + s * (1 - t) * (uy0[k, i + 1] + uy1[k, i + 1])
                            + (1 - s) * t * (uy0[k + 1, i] + uy1[k + 1, i])
                            + s * t * (uy0[k + 1, i + 1] + uy1[k + 1, i + 1]))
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
                if fabs(Px[k, i]) > 1e-12 * ub and ub > 0.0:
                    lx = pcx / Px[k, i]
                    if lx < lam_lo or lx > lam_hi:
                        lx = 1.0
                ub = fabs(pcy) + fabs(Py[k, i])
                if fabs(Py[k, i]) > 1e-12 * ub and ub > 0.0:
                    ly = pcy / Py[k, i]
                    if ly < lam_lo or ly > lam_hi:
                        ly = 1.0
            x[p] += lx * upx[p] * dt
            y[p] += ly * upy[p] * dt


def thermo(int[::1] mat, int[::1] pk, int[::1] pi, double[::1] rho, double[::1] e,
           double[::1] vol, Py_ssize_t n, double[:, :, ::1] r_ratio, double[:, :, ::1] de,
           double[:, :, ::1] v_ratio, int[::1] floor):
    """Formulas (1)-(3): each particle follows its material's Lagrangian change in its cell:
    rho_p *= rho_m'/rho_m, e_p += e_m' - e_m, V_p *= V_m'/V_m (mass kept; energy sums match).
    Formula (2) is additive: a particle colder than its material's mean can be taken below
    e = 0 by an expansion; where floor[material] (ideal gases) it stops at 0. Returns the
    energy that added (mass x the part not taken)."""
    cdef Py_ssize_t p
    cdef double d, added = 0.0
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


def merge(double[::1] x, double[::1] y, int[::1] pk, int[::1] pi, int[::1] mat,
          double[::1] vol, double[::1] rho, double[::1] e, long[::1] pid, long[::1] lin,
          Py_ssize_t n, int[::1] start, int[::1] order, Py_ssize_t NX,
          double[::1] dxc, double[::1] dyc, double[:, ::1] cvol,
          double dist, double vmin, int nmax, double[:, ::1] ph, int[::1] hmax):
    """Merging (§7) cell by cell (start/order: bucket by key pk * NX + pi). Two particles of one
    material merge if one is the other's daughter, both are daughters of one mother, they are
    closer than dist (in cell widths), one is smaller than vmin of the cell volume, or the cell
    holds more than nmax. Mass, energy and volume are conserved; daughter + mother keeps the
    mother's position and identity, otherwise the mass-weighted position. A merged-away
    particle gets vol = 0 (compacted by the caller). History (ph, hmax): max or mass-weighted.
    Returns the number merged away."""
    cdef Py_ssize_t c, nk = start.shape[0] - 1, a, b, p, q, k, i, merged = 0, count, s, kk, ii
    cdef double m1, m2, dd, best
    cdef int crit, again
    with nogil:
        for c in range(nk):
            if start[c + 1] - start[c] < 2:
                continue
            k = c // NX
            i = c - k * NX
            again = 1
            while again:
                again = 0
                for a in range(start[c], start[c + 1]):
                    p = order[a]
                    if vol[p] <= 0.0:
                        continue
                    for b in range(a + 1, start[c + 1]):
                        q = order[b]
                        if vol[q] <= 0.0 or mat[q] != mat[p] or vol[p] <= 0.0:
                            continue
                        crit = 0
                        if lin[q] == pid[p] or lin[p] == pid[q]:
                            crit = 1
                        elif lin[p] >= 0 and lin[p] == lin[q]:
                            crit = 2
                        elif (fabs(x[p] - x[q]) < dist * dxc[i]
                              and fabs(y[p] - y[q]) < dist * dyc[k]):
                            crit = 3
                        elif vol[p] < vmin * cvol[k, i] or vol[q] < vmin * cvol[k, i]:
                            crit = 5
                        if crit:
                            _merge_pair(p, q, x, y, vol, rho, e, pid, lin, ph, hmax)
                            merged += 1
                            again = 1
                # too many particles of one material: merge its smallest into its nearest
                for a in range(start[c], start[c + 1]):
                    p = order[a]
                    if vol[p] <= 0.0:
                        continue
                    count = 0
                    for b in range(start[c], start[c + 1]):
                        if vol[order[b]] > 0.0 and mat[order[b]] == mat[p]:
                            count += 1
                    if count <= nmax:
                        continue
                    s = -1
                    best = 1e300
                    for b in range(start[c], start[c + 1]):
                        q = order[b]
                        if vol[q] > 0.0 and mat[q] == mat[p] and vol[q] < best:
                            best = vol[q]
                            s = q
                    q = -1
                    best = 1e300
                    for b in range(start[c], start[c + 1]):
                        kk = order[b]
                        if kk == s or vol[kk] <= 0.0 or mat[kk] != mat[s]:
                            continue
                        dd = (x[kk] - x[s]) ** 2 + (y[kk] - y[s]) ** 2
                        if dd < best:
                            best = dd
                            q = kk
                    if q >= 0:
                        _merge_pair(q, s, x, y, vol, rho, e, pid, lin, ph, hmax)
                        merged += 1
                        again = 1
                        break
    return merged


cdef inline void _merge_pair(Py_ssize_t p, Py_ssize_t q, double[::1] x, double[::1] y,
                             double[::1] vol, double[::1] rho, double[::1] e, long[::1] pid,
                             long[::1] lin, double[:, ::1] ph, int[::1] hmax) noexcept nogil:
    """Merge q into p (or p into q where q is p's mother): the survivor is slot p."""
    cdef double m1 = rho[p] * vol[p], m2 = rho[q] * vol[q], m = m1 + m2
    cdef Py_ssize_t v
    for v in range(ph.shape[0]):
        if hmax[v]:
            if ph[v, q] > ph[v, p]:
                ph[v, p] = ph[v, q]
        elif m > 0.0:
            ph[v, p] = (ph[v, p] * m1 + ph[v, q] * m2) / m
    if lin[p] == pid[q]:  # q is p's mother: the result is the mother, at her position
        x[p] = x[q]
        y[p] = y[q]
        pid[p] = pid[q]
        lin[p] = lin[q]
    elif lin[q] == pid[p]:
        pass  # p is the mother: keeps position and identity
    else:
        if m > 0.0:
            x[p] = x[p] + (x[q] - x[p]) * m2 / m
            y[p] = y[p] + (y[q] - y[p]) * m2 / m
        if m2 > m1:
            pid[p] = pid[q]
            lin[p] = lin[q]
    e[p] = (e[p] * m1 + e[q] * m2) / m if m > 0.0 else e[p]
    vol[p] = vol[p] + vol[q]
    rho[p] = m / vol[p]
    vol[q] = 0.0


def ke_to_particles(double[:, ::1] dk, int[::1] pk, int[::1] pi, int[::1] mat,
                    int[::1] is_pmat, double[::1] e, double[::1] rho, double[::1] vol,
                    Py_ssize_t n, int[::1] floor):
    """The remap's kinetic-energy defect (see _remap.ke_to_cells) to the particles: each gets
    its cell's share per unit mass, as the cell's materials do (so §8 keeps it); where
    floor[material] none is taken below e = 0. Returns the energy the floor added."""
    cdef Py_ssize_t p, k, i
    cdef double de, dp, added = 0.0
    with nogil:
        for p in range(n):
            k = pk[p]
            i = pi[p]
            de = 0.25 * (dk[k, i] + dk[k, i + 1] + dk[k + 1, i] + dk[k + 1, i + 1])
            dp = floored(e[p], de) if floor[mat[p]] else de
            added += rho[p] * vol[p] * (dp - de)
            e[p] += dp
    return added
