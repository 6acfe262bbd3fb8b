# The particle sweep of the remap (docs/method.md, "Particles as boxes"; the paper's §4, §5, §8):
# the monotonised sweep (splitting so that the volume particles carry across a face equals the
# scheme's volume flux) and classical PIC. particle_sweep runs the faces (_faces: what each
# face takes, by the primitives of _transfer.pxd) and then the cells (_cells: the particles'
# sums, the grid materials by the concentration method, the history's grid copy) on blocks of
# lines, one a thread (balanced_cuts). Under MPM the lines that hold no particle material go by
# the grid sweep instead (grid_lines, _multi._mm_lines): the same faces and cells, bit for bit.
#
# The sweep works on "lines" (rows for the x sweep; the y sweep's SweepGrid holds every grid
# array transposed, and the sweep takes the particle arrays with the roles of x/y, wx/wy, sx/sy
# and pi/pk swapped: _parts.pxd, Parts), like _multi.advect_mm, whose concentration method it
# applies to the grid materials. The kernels' shared types (ParticleArrays, SweepGrid,
# ParticleWork) are in _particles.pyx; the Lagrangian stage's particle kernels in
# _plagrange.pyx, merging in _pmerge.pyx.

from libc.math cimport fabs
from cython.parallel cimport prange

from mmpc._inline cimport (CellSums, add_material, cap_to, cell_walk, clamp, conc_class,
                            conc_fill, conc_fill_class, cut, grid_material, material_flux,
                            other_face, room_left, swept_volume, sweep_cell, walk)
from mmpc._particles cimport (MPM, PIC, ParticleArrays, ParticleWork, SweepGrid,
                               bucket_cells)
from mmpc._parts cimport Parts, move_block, parts_view, reorder_new
from mmpc._pgrid cimport grid_history
from mmpc._transfer cimport cross_fill, from_grid, take_nearest, unfilled
from mmpc._multi cimport _mm_lines

from mmpc._particles cimport no_value

# the history's "no value yet" (_particles.NO_VALUE)
cdef double NONE = no_value()

# a rough weight of a particle's work in a sweep against a cell's, for dividing the lines among
# threads (not tuned: it only balances the threads, the result does not depend on it)
cdef double PWEIGHT = 0.25
# room the sweep needs per face beyond one split per particle and face side: a slab from the
# nearest particle per filling stage (four classes and the last) and one particle per material
# entering from the grid form (conflict b); stages/particles.py reserves it (SWEEP_FACE_ROOM)
cdef Py_ssize_t FACE_ROOM = 5
SWEEP_FACE_ROOM = FACE_ROOM
# under PIC the grid materials of a cell with particles keep at least this share of the cell
# (the particles take the rest; _cells)
cdef double PIC_GRID_MIN = 1e-6
# under PIC a cell whose materials hold less than this share of it is void but for them (they
# keep their volume rather than being stretched over the cell; _cells)
cdef double PIC_EMPTY = 1e-9
# the lines without particle material go by the grid sweep (grid_lines); switched off only to
# show that this changes nothing (tests/test_walk.py)
cdef bint GRID_LINES = True


def grid_lines_on(bint on):
    """Let the lines without particle material go by the grid sweep (the default) or not;
    returns the previous setting. Either gives the same run, bit for bit."""
    global GRID_LINES
    old = GRID_LINES
    GRID_LINES = on
    return old


def particle_sweep(SweepGrid grid, ParticleArrays parts, ParticleWork work, Py_ssize_t n,
                   long next_id, bint first, int order, int method, int r0, int r1,
                   bint follow):
    """One directional sweep with particles, on lines [r0, r1) of grid (a SweepGrid: the
    direction's arrays, SWEEP_ARRAYS); parts: the particles 0..n-1 (ids from next_id on for
    the new ones); work: scratch (ParticleWork, one block of lines per thread row);
    order: the remap order; method: Method.MPM or Method.PIC.

    Per face, with the donor D's content at the start of the sweep (the paper's §4, §5):
    MPM (docs/method.md, "Particles as boxes"): the parts of D's boxes beyond the face fill
    the flux; if they carry more, each gives the same share (pro rata); if less and D holds no
    grid material, each gives as much more; the leading part of a box goes over as a daughter,
    the pair keeping the box's first moment. Then D's grid materials by the concentration
    method; then slabs from D's boxes nearest the face. A donor holding two or more particle
    materials gives by the concentration classes alone (its boxes overlap, their positions do
    not order its materials): in each class its grid materials, then slabs of its particle
    materials of that class nearest the face. Faces without flux (walls, the axis) push the
    boxes that reach over back inside.
    PIC: crossing particles go over whole; grid materials fill what is left (never below 0);
    after the sweep the particle materials take the volume the grid materials leave.
    Grid materials and particle materials in cells without particles go by _multi's rules.
    Returns (n, next_id): the particle count and the next free id after the splits.
    Particles that end in a cell without their material's pband bit are deleted into the grid
    form there (conflict (a) of §6; grid.gone); a daughter left behind by a split towards such
    a cell is an ordinary particle. Grid-form material entering a cell where it is on
    particles becomes a particle there (conflict (b)), a box against the face with the cell's
    width across (ocent, owid, odiv). In the first sweep a box's part beyond a face is divided
    by its strain across (beyond()). follow: the particles' volumes follow their cells' (below).
    The lines are cut into work.threads blocks (by their cells and particles, balanced_cuts),
    each run on a thread, making its particles in its own range of the arrays; they are
    compacted and put in line order after (reorder_new), so the result does not depend on the
    blocks. The arrays need room for 3 n + (FACE_ROOM + nmat) faces particles (checked): a
    particle splits at most once at each of its cell's two faces.
    History (mmpc.history): the particles' values parts.h; the grid copy grid.hg, advected
    here where a particle material is in grid form (interior cells, ng ghost layers) with the
    material's mass fluxes, combined by max where hmax[v] else mass-weighted; particles
    deleted into the grid form give it theirs, particles created from grid-form inflow take
    the donor's.
    """
    cdef Py_ssize_t nm = grid.vf.shape[0], NL = grid.vf.shape[1], NC = grid.vf.shape[2]
    cdef Py_ssize_t m, p, r = 0, j = 0  # r, j: set by walk()
    cdef double scale
    cdef long nid = next_id
    cdef Py_ssize_t nn = n, nh = parts.nh, v
    cdef double hval
    cdef Py_ssize_t outer, inner, a, b
    # lines are independent: walk them in memory order (the y sweep's transposed arrays are
    # contiguous across lines, so there faces and cells go line-interleaved); the particles a
    # sweep makes are then put in line-by-line order (reorder_new), so the result does not
    # depend on the walk
    cdef bint along = grid.vf.strides[2] <= grid.vf.strides[1]
    cdef Py_ssize_t blk, nb = work.threads
    if nb > r1 - r0:
        nb = r1 - r0
    if nb < 1:
        nb = 1
    if 3 * n + (FACE_ROOM + nm) * (r1 - r0) * (NC + 1) > parts.cap:
        raise ValueError("particle_sweep: the particle arrays have no room for a sweep's splits "
                         "(Particles.ensure)")
    work.reserve(parts.cap)
    cdef Parts P = parts_view(parts, grid.axis, grid.radial, first, &work.keys[0])
    cdef double[:, :, :] pV = grid.pV, pM = grid.pM, pE = grid.pE, ratio = grid.ratio
    cdef int[:, :, :] gone = grid.gone
    cdef double[:, :, :, :] hp = grid.hp
    cdef int[:, :] has_p = grid.has_p
    cdef int[::1] hmax = grid.hmax
    cdef Py_ssize_t* base = &work.base[0]
    cdef Py_ssize_t* end = &work.end[0]
    cdef Py_ssize_t* cuts = &work.cuts[0]
    cdef int[::1] glines = work.glines
    with nogil:
        bucket_cells(P.pb, P.pa, n, NC, work.start, work.order, work.cursor)
        grid_lines(grid, work, method, r0, r1, along)
        # which cells hold particles of which material (start of the sweep); like the sums
        # below, a scratch array read only on the lines the particle sweep walks itself
        outer = NL if along else NC
        inner = NC if along else NL
        for a in range(outer):
            for b in range(inner):
                if along:
                    if not glines[a]:
                        has_p[a, b] = 0
                elif not glines[b]:
                    has_p[b, a] = 0
        for p in range(n):
            has_p[P.pb[p], P.pa[p]] |= (1 << P.mat[p])
        # the faces, a block of lines per thread, each making its particles in its own range
        balanced_cuts(work.start, NC, r0, r1, nb, cuts)
        base[0] = n
        for blk in range(nb):
            a = cuts[blk]
            b = cuts[blk + 1]
            base[blk + 1] = (base[blk] + 2 * (work.start[b * NC] - work.start[a * NC])
                             + (FACE_ROOM + nm) * (b - a) * (NC + 1))
        if nb == 1:
            end[0] = _block_faces(P, grid, work, 0, first, order, method, r0, r1, n, next_id,
                                  along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                end[blk] = _block_faces(P, grid, work, blk, first, order, method, cuts[blk],
                                        cuts[blk + 1], base[blk], next_id + base[blk] - n,
                                        along)
        nn = n
        for blk in range(nb):
            move_block(P, base[blk], nn, end[blk] - base[blk])
            nn += end[blk] - base[blk]
        if nn > n and (nb > 1 or not along):
            reorder_new(P, n, nn, next_id, NL * (NC + 1), work)
        nid = next_id + (nn - n)
        # particle sums per cell after the sweep: pV, pM, pE and gone are zero wherever no
        # particle is (the sweep clears them at its particles' cells when it is done, below;
        # they are made zero); the history's start from "no value" on the lines walked here
        outer = NL if along else NC
        inner = NC if along else NL
        for v in range(nh):
            for m in range(nm):
                for a in range(outer):
                    for b in range(inner):
                        walk(along, 0, a, b, &r, &j)
                        if not glines[r]:
                            hp[v, m, r, j] = NONE if hmax[v] else 0.0
        for p in range(nn):
            if P.vol[p] <= 0.0:
                continue
            pV[P.mat[p], P.pb[p], P.pa[p]] += P.vol[p]
            pM[P.mat[p], P.pb[p], P.pa[p]] += P.rho[p] * P.vol[p]
            pE[P.mat[p], P.pb[p], P.pa[p]] += P.rho[p] * P.vol[p] * P.e[p]
            for v in range(nh):
                hval = P.h[v * P.hs + p]
                if hmax[v]:
                    if hval > hp[v, P.mat[p], P.pb[p], P.pa[p]]:
                        hp[v, P.mat[p], P.pb[p], P.pa[p]] = hval
                else:
                    hp[v, P.mat[p], P.pb[p], P.pa[p]] += P.rho[p] * P.vol[p] * hval
        # cell update (line-parallel only along rows: across lines, the y sweep, two threads
        # took as long as one for it, measured; its faces do gain)
        if nb == 1 or not along:
            _block_cells(grid, work, first, method, r0, r1, along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                _block_cells(grid, work, first, method, cut(r0, r1, blk, nb),
                             cut(r0, r1, blk + 1, nb), along)
        # `follow`: each particle's volume (and density) follow its cell's material volume -- a
        # round-off correction under MPM; under PIC with gas dynamics the paper's relaxation of
        # the particles to their cell. Under PIC in pure advection the particles keep theirs: a
        # cell they crowd holds them denser than they are, and they are as large as before when
        # they spread again (PIC's flaw is that noise, not a loss of volume)
        for p in range(nn):
            if follow and P.vol[p] > 0.0 and pV[P.mat[p], P.pb[p], P.pa[p]] != 0.0:
                scale = ratio[P.mat[p], P.pb[p], P.pa[p]]
                P.vol[p] *= scale
                if scale > 0.0:
                    P.rho[p] /= scale
        for p in range(nn):  # zero again where they are not
            pV[P.mat[p], P.pb[p], P.pa[p]] = 0.0
            pM[P.mat[p], P.pb[p], P.pa[p]] = 0.0
            pE[P.mat[p], P.pb[p], P.pa[p]] = 0.0
            gone[P.mat[p], P.pb[p], P.pa[p]] = 0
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


cdef void grid_lines(SweepGrid g, ParticleWork W, int method, Py_ssize_t r0, Py_ssize_t r1,
                     bint along) noexcept nogil:
    """W.glines[r] = 1 for the lines [r0, r1) that hold no particle and no particle material in
    grid form at the start of the sweep, under MPM: there nothing of the particle sweep's own
    happens (no particle to split, none made from grid-form inflow, no history to carry, the
    cells' particle sums zero), and the grid sweep (_multi._mm_lines) makes the same fluxes and
    cells bit for bit (docs/decisions.md, "Lines without particle material go by the grid
    sweep"). Under PIC a cell without particles still has PIC's own rules (its void, the
    massless remnant), so its lines stay here; so do the lines outside [r0, r1). W.start: the
    particles bucketed by cell; the fractions are read in memory order (along: line by line)."""
    cdef double[:, :, :] vf = g.vf
    cdef int[::1] is_pmat = g.is_pmat, start = W.start, gl = W.glines
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], r, j, m
    for r in range(vf.shape[1]):
        gl[r] = 0
    if not GRID_LINES or method != MPM:
        return
    for r in range(r0, r1):
        gl[r] = start[(r + 1) * NC] == start[r * NC]
    for m in range(nm):
        if not is_pmat[m]:
            continue
        if along:
            for r in range(r0, r1):
                j = 0
                while gl[r] and j < NC:
                    if vf[m, r, j] != 0.0:
                        gl[r] = 0
                    j += 1
        else:
            for j in range(NC):
                for r in range(r0, r1):
                    if vf[m, r, j] != 0.0:
                        gl[r] = 0


cdef inline Py_ssize_t run_end(int[::1] glines, Py_ssize_t s, Py_ssize_t r1) noexcept nogil:
    """The end of the run of lines from s (before r1) that all go by the grid sweep, or all do
    not (glines: grid_lines)."""
    cdef Py_ssize_t r = s + 1
    while r < r1 and glines[r] == glines[s]:
        r += 1
    return r


cdef Py_ssize_t _block_faces(Parts P, SweepGrid g, ParticleWork W, Py_ssize_t row, bint first,
                             int order, int method, Py_ssize_t r0, Py_ssize_t r1,
                             Py_ssize_t nn, long nid, bint along) noexcept nogil:
    """The faces of one block of lines [r0, r1) (_faces; row: its row of W's per-thread work):
    each run of lines that go by the grid sweep (W.glines) through _mm_lines, faces and cells
    at once (its particle face fluxes pfm zero), the others through _faces. Returns the index
    after the last particle made (their ids go from nid on, in that order)."""
    cdef double[:, :, :] pfm = g.pfm
    cdef Py_ssize_t r = r0, s, m, r2, j, NF = pfm.shape[2], made
    while r < r1:
        s = r
        r = run_end(W.glines, s, r1)
        if W.glines[s]:
            # (order 3: the particle sweep's grid materials take order 2's fluxes, _faces)
            _mm_lines(first, order if order < 3 else 2, g.mats, g.vol, g.faces,
                      &W.avail[row, 0], &W.room[row, 0], &W.cls[row, 0], s, r, W.prev)
            for m in range(pfm.shape[0]):  # (in memory order)
                if along:
                    for r2 in range(s, r):
                        for j in range(NF):
                            pfm[m, r2, j] = 0.0
                else:
                    for j in range(NF):
                        for r2 in range(s, r):
                            pfm[m, r2, j] = 0.0
        else:
            made = _faces(P, g, W, row, first, order, method, s, r, nn, nid, along)
            nid += made - nn
            nn = made
    return nn


cdef void _block_cells(SweepGrid g, ParticleWork W, bint first, int method, Py_ssize_t r0,
                       Py_ssize_t r1, bint along) noexcept nogil:
    """The cell update of the lines [r0, r1) that do not go by the grid sweep (_cells; those
    that do were updated with their faces, _block_faces)."""
    cdef Py_ssize_t r = r0, s
    while r < r1:
        s = r
        r = run_end(W.glines, s, r1)
        if not W.glines[s]:
            _cells(g, W.prev, first, method, s, r, along)


cdef Py_ssize_t _faces(Parts P, SweepGrid g, ParticleWork W, Py_ssize_t row, bint first,
                       int order, int method, Py_ssize_t r0, Py_ssize_t r1, Py_ssize_t nn,
                       long nid, bint along) noexcept nogil:
    """particle_sweep's faces on the lines [r0, r1) (one block of lines; row: its row of W's
    per-thread work): the fluxes, and the particles moved, split and made (from index nn on,
    with ids from nid). Returns the index after the last particle made."""
    cdef double[:, :, :] vf = g.vf, rho_m = g.rho_m, e_m = g.e_m
    cdef double[:, :] own = g.own, other = g.other, vol = g.vol, mf = g.mf, ef = g.ef
    cdef double[:, :, :] fv = g.fv, fm = g.fm, fe = g.fe, pfm = g.pfm
    cdef double[:, :, :, :] hg = g.hg, hf = g.hf
    cdef double[::1] edges = g.edges, ocent = g.ocent, owid = g.owid, odiv = g.odiv
    cdef int[::1] is_pmat = g.is_pmat, hmax = g.hmax, start = W.start, border = W.order
    cdef int[:, :] has_p = g.has_p, pband = g.pband
    cdef double* avail = &W.avail[row, 0]
    cdef double* room = &W.room[row, 0]
    cdef double* pmf = &W.pmf[row, 0]
    cdef int* cls = &W.cls[row, 0]
    cdef int* onp = &W.onp[row, 0]
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], nh = P.nh
    cdef Py_ssize_t m, q, b0, b1, p, c, v, outer, inner, a, b, r = 0, j = 0  # r, j: walk()
    cdef int D, A, U, L, nonp, gridD, mask
    cdef double f, F, sgn, edge, pvD, R, dlo, dhi, alo, ahi
    cdef double pflux_e, taken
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
            edge = edges[j]
            if f == 0.0:
                # no flux (walls, the axis, fluid at rest): the boxes of both cells that reach
                # over the face are pushed back to their side
                L = <int>clamp(j - 1, NC)
                D = <int>clamp(j, NC)
                if L != D:
                    for q in range(start[r * NC + L], start[r * NC + L + 1]):
                        p = border[q]
                        if P.pa[p] == L and P.s[p] + 0.5 * P.ws[p] > edge:
                            P.s[p] = edge - 0.5 * P.ws[p]
                    for q in range(start[r * NC + D], start[r * NC + D + 1]):
                        p = border[q]
                        if P.pa[p] == D and P.s[p] - 0.5 * P.ws[p] < edge:
                            P.s[p] = edge + 0.5 * P.ws[p]
                continue
            if f > 0.0:
                D = <int>clamp(j - 1, NC); A = <int>clamp(j, NC); U = <int>clamp(j - 2, NC)
                sgn = 1.0
            else:
                D = <int>clamp(j, NC); A = <int>clamp(j - 1, NC); U = <int>clamp(j + 1, NC)
                sgn = -1.0
            F = fabs(f)
            b0 = start[r * NC + D]
            b1 = start[r * NC + D + 1]
            dlo = edges[D]
            dhi = edges[D + 1]
            alo = edges[A]
            ahi = edges[A + 1]
            for m in range(nm):
                pmf[m] = 0.0
            pflux_e = 0.0
            R = F
            pvD = swept_volume(first, vol, own, other, r, D)
            # materials on particles in D (onp), D's grid materials' classes (cls)
            nonp = 0
            gridD = 0
            for m in range(nm):
                avail[m] = vf[m, r, D] * pvD
                room[m] = room_left(avail[m], rho_m[m, r, D], fv, m, r, j, sgn)
                onp[m] = 1 if (has_p[r, D] >> m) & 1 else 0
                nonp += onp[m]
                if onp[m]:
                    cls[m] = -1
                else:
                    cls[m] = conc_class(vf[m, r, D], vf[m, r, A], vf[m, r, U])
                    if cls[m] >= 0 and avail[m] > 0.0:
                        gridD = 1
            if method == PIC:
                # crossing particles go over whole; grid materials fill what is left
                R = cross_fill(P, border, b0, b1, D, A, onp, edge, alo, ahi, R, sgn, 0, 0,
                               &nn, &nid, &pmf[0], &pflux_e)
                R = unfilled(R, F)
                R = conc_fill(avail, room, cls, nm, R, sgn, fv, r, j)
            elif nonp >= 2:
                # two or more particle materials: by the classes (onp = 1 + class)
                for m in range(nm):
                    if onp[m]:
                        c = conc_class(vf[m, r, D], vf[m, r, A], vf[m, r, U])
                        onp[m] = <int>(1 + (c if c >= 0 else 2))
                for c in range(4):
                    R = conc_fill_class(avail, room, cls, nm, <int>c, R, sgn, fv, r, j)
                    R = unfilled(R, F)
                    mask = 0
                    for m in range(nm):
                        if onp[m] == 1 + c:
                            mask |= 1 << m
                    if mask and R > 0.0:
                        R = take_nearest(P, border, b0, b1, D, A, mask, edge, dlo, dhi, alo,
                                         ahi, R, sgn, &nn, &nid, &pmf[0], &pflux_e)
                        R = unfilled(R, F)
            else:
                # the boxes' parts beyond the face, then the grid materials
                if nonp:
                    R = cross_fill(P, border, b0, b1, D, A, onp, edge, alo, ahi, R, sgn, 1,
                                   not gridD, &nn, &nid, &pmf[0], &pflux_e)
                    R = unfilled(R, F)
                R = conc_fill(avail, room, cls, nm, R, sgn, fv, r, j)
            for m in range(nm):
                if fv[m, r, j] == 0.0 or rho_m[m, r, D] <= 0.0:
                    continue
                material_flux(order, fv[m, r, j], sgn, vf[m, r, D] * pvD, rho_m[m, r, U],
                              rho_m[m, r, D], rho_m[m, r, A], e_m[m, r, U], e_m[m, r, D],
                              e_m[m, r, A], vf[m, r, U] > 0.0 and vf[m, r, A] > 0.0,
                              &fm[m, r, j], &fe[m, r, j])
                taken = other_face(fm, m, r, j, sgn)
                if taken > 0.0:
                    cap_to(&fm[m, r, j], &fe[m, r, j], rho_m[m, r, D] * avail[m] - taken)
                mf[r, j] += fm[m, r, j]
                ef[r, j] += fe[m, r, j]
                if is_pmat[m] and fm[m, r, j] != 0.0:
                    for v in range(nh):
                        hf[v, m, r, j] = (hg[v, m, r, D] if hmax[v]
                                          else fm[m, r, j] * hg[v, m, r, D])
                if is_pmat[m] and (pband[r, A] >> m) & 1 and fm[m, r, j] != 0.0:
                    # conflict (b) (§6): grid-form material entering a cell where it is on
                    # particles becomes a particle there (from_grid)
                    nn = from_grid(P, nn, A, <int>r, <int>m, edge, sgn, alo, ahi, fv[m, r, j],
                                   fm[m, r, j], fe[m, r, j], ocent[r], owid[r], odiv[r], hg, D,
                                   &nid)
            R = unfilled(R, F)
            if R > 0.0 and method == MPM and nonp:
                # still short: slabs from D's particles nearest the face (any material)
                R = take_nearest(P, border, b0, b1, D, A, has_p[r, D], edge, dlo, dhi, alo, ahi,
                                 R, sgn, &nn, &nid, &pmf[0], &pflux_e)
            for m in range(nm):
                pfm[m, r, j] = pmf[m]
                mf[r, j] += pmf[m]
            ef[r, j] += pflux_e
    return nn


cdef void _cells(SweepGrid g, double[:, :, ::1] prev, bint first, int method, Py_ssize_t r0,
                 Py_ssize_t r1, bint along) noexcept nogil:
    """particle_sweep's cell update on the lines [r0, r1) (one block of lines)."""
    cdef double[:, :, :] vf = g.vf, rho_m = g.rho_m, e_m = g.e_m
    cdef double[:, :] own = g.own, other = g.other, vol = g.vol, rho = g.rho, e = g.e
    cdef double[:, :, :] fv = g.fv, fm = g.fm, fe = g.fe
    cdef double[:, :, :] pV = g.pV, pM = g.pM, pE = g.pE, ratio = g.ratio
    cdef int[:, :, :] gone = g.gone
    cdef double[:, :, :, :] hg = g.hg, hf = g.hf, hp = g.hp
    cdef int[::1] is_pmat = g.is_pmat, hmax = g.hmax
    cdef int[:, :] has_p = g.has_p, pband = g.pband
    cdef Py_ssize_t nm = vf.shape[0], NC = vf.shape[2], nh = hg.shape[0], ng = g.ng
    cdef Py_ssize_t m, outer, inner = 0, a, b, r = 0, j = 0  # set by cell_walk(), walk()
    cdef double take, vgrid, vpart, scale, M0
    cdef int void_m = g.void_m
    cdef CellSums tot
    cdef double pv = 0.0, vpost = 0.0, vmm = 0.0, mmm = 0.0, emm = 0.0  # set by sweep_cell(),
    #                                                                  grid_material()
    # cell update
    outer = cell_walk(prev, nm, r0, r1, NC, along, &inner)
    for a in range(outer):
        for b in range(inner):
            sweep_cell(along, r0, a, b, first, vol, own, other, &r, &j, &pv, &vpost, &tot)
            vgrid = 0.0
            vpart = 0.0
            for m in range(nm):
                if is_pmat[m] and (pband[r, j] >> m) & 1:
                    # on particles here: the particles' sums (§8)
                    prev[0, m, r] = vf[m, r, j]
                    prev[1, m, r] = rho_m[m, r, j]
                    prev[2, m, r] = e_m[m, r, j]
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
                    vf[m, r, j] = vmm
                else:
                    # grid form; where particles came over, conflict (a): they are deleted into
                    # it (their sums join its content)
                    M0 = grid_material(pv, vpost, pV[m, r, j], pM[m, r, j], pE[m, r, j], prev,
                                       vf, rho_m, e_m, fv, fm, fe, m, r, j, &vmm, &mmm, &emm)
                    if method == PIC and mmm <= 0.0 and vmm > 0.0 and (
                            M0 > 0.0 or fm[m, r, j] != 0.0 or fm[m, r, j + 1] != 0.0):
                        # PIC: matter whose mass has all left (its faces took it at a density
                        # above its own) keeps no volume either
                        vmm = 0.0
                        vf[m, r, j] = 0.0
                    if pV[m, r, j] > 0.0:
                        gone[m, r, j] = 1  # (0 from the sums above)
                    if is_pmat[m] and ng <= j < NC - ng and mmm > 0.0:
                        grid_history(hg, hf, hp, hmax, nh, m, r, j, M0, mmm,
                                     fm[m, r, j] > 0.0, fm[m, r, j + 1] < 0.0,
                                     pV[m, r, j] > 0.0)
                    vgrid += vmm
                add_material(&tot, vmm, mmm, emm)
            if method == PIC and vpart > 0.0:
                # the particles keep their volumes (so pure advection keeps every material's)
                # and the grid materials take the rest of the cell, their masses kept; only
                # where that would leave them less than PIC_GRID_MIN of the cell, or in a cell
                # of particles alone, do the particles take what the grid materials leave.
                # PIC's void (a hole whole particles left) closes where particles are
                if void_m >= 0 and vf[void_m, r, j] > 0.0:
                    vf[void_m, r, j] = 0.0
                    vgrid = 0.0  # (summed again: what is left may be round-off of a difference)
                    for m in range(nm):
                        if not ((pV[m, r, j] > 0.0 and not gone[m, r, j])
                                or (has_p[r, j] >> m) & 1) and vf[m, r, j] > 0.0:
                            vgrid += vf[m, r, j]
                if vgrid > 0.0:
                    take = vpost - vpart
                    if take < PIC_GRID_MIN * vpost:
                        take = PIC_GRID_MIN * vpost
                    scale = take / vgrid
                    for m in range(nm):
                        if not ((pV[m, r, j] > 0.0 and not gone[m, r, j])
                                or (has_p[r, j] >> m) & 1) and vf[m, r, j] > 0.0:
                            vf[m, r, j] *= scale
                            rho_m[m, r, j] /= scale
                    vgrid = take
                scale = (vpost - vgrid) / vpart
                for m in range(nm):
                    if pV[m, r, j] > 0.0 and not gone[m, r, j]:
                        vf[m, r, j] *= scale
                tot.v = vpost
            elif method == PIC and void_m >= 0 and tot.v <= PIC_EMPTY * vpost:
                # a cell that whole particles left with (next to) nothing: PIC's void takes it
                vf[void_m, r, j] += vpost - tot.v
                tot.v = vpost
            for m in range(nm):
                vf[m, r, j] = vf[m, r, j] / tot.v if tot.v > 0.0 else 0.0
                # the density that keeps the material's mass in its final volume
                vmm = vf[m, r, j] * vpost
                if pV[m, r, j] > 0.0:
                    if gone[m, r, j]:
                        ratio[m, r, j] = 0.0  # deleted into the grid form
                    else:
                        rho_m[m, r, j] = pM[m, r, j] / vmm if vmm > 0.0 else 0.0
                        ratio[m, r, j] = vmm / pV[m, r, j]
                elif vmm > 0.0 and tot.v != vpost:
                    rho_m[m, r, j] *= tot.v / vpost
            rho[r, j] = tot.m / vpost
            e[r, j] = tot.e / tot.m if tot.m > 0.0 else 0.0
