# Marker-particle kernels of the remap (docs/method.md, "Particles as boxes"; the paper's §4, §5,
# §8): the monotonised sweep (splitting so that the volume particles carry across a face equals
# the scheme's volume flux) and classical PIC. The Lagrangian stage's particle kernels are in
# _plagrange.pyx, merging in _pmerge.pyx.
#
# Particles are a struct of arrays: x, y (centre), wx, wy (the widths of the box the particle
# stands for), sx, sy (the boxes' strain in this step's Lagrangian stage), pk, pi (cell row and
# column, ghost-layer indices as the grid), mat, vol, rho, e, pid (id), lin (lineage: the
# original mother's id, or -1 for a particle that is nobody's daughter).
#
# The sweep works on "lines" (rows for the x sweep; the y sweep's SweepGrid holds every grid
# array transposed, and the sweep takes the particle arrays with the roles of x/y, wx/wy, sx/sy
# and pi/pk swapped), like _multi.advect_mm, whose concentration method it applies to the grid
# materials. The kernels' shared types (ParticleArrays, SweepGrid, ParticleWork) are declared in
# _particles.pxd.

from libc.math cimport fabs, sqrt
from cython.parallel cimport prange

import numpy as np

from mmpc._boxes cimport box_cut, box_measure
from mmpc._inline cimport (CellSums, add_material, cap_to, cell_walk, clamp, conc_class,
                            conc_fill, conc_fill_class, cut, grid_material, material_flux,
                            other_face, room_left, swept_volume,
                            sweep_cell, walk)


# "no value yet" of a max-combined history variable, below any value one takes (the combine by
# max starts from it; mmpc.solver and mmpc.particles use it too)
NO_VALUE = -1e300
cdef double NONE = NO_VALUE


cdef class ParticleArrays:
    """The particle store's arrays as the kernels take them (mmpc.particles.ParticleStore:
    FIELDS and the history h, nh x capacity). Taken once per capacity: the store makes a new
    one when it reallocates (ParticleStore.kernel_arrays)."""

    def __init__(self, store):
        self.x = store.x
        self.y = store.y
        self.wx = store.wx
        self.wy = store.wy
        self.sx = store.sx
        self.sy = store.sy
        self.vol = store.vol
        self.rho = store.rho
        self.e = store.e
        self.pk = store.pk
        self.pi = store.pi
        self.mat = store.mat
        self.pid = store.pid
        self.lin = store.lin
        self.h = store.h
        self.cap = self.vol.shape[0]
        self.nh = self.h.shape[0]


SWEEP_ARRAYS = {
    # name: role (every cell array is indexed [line, cell along the sweep], materials first;
    # face arrays have one more cell along; the y sweep passes the transposed views)
    "vf": "material volume fractions (nmat, lines, NC), updated",
    "rho_m": "material densities, updated",
    "e_m": "material specific internal energies, updated",
    "rho": "cell density (lines, NC), out",
    "e": "cell specific internal energy, out",
    "own": "the step's face volume fluxes along the sweep (lines, NC + 1)",
    "other": "the face volume fluxes across (for the swept volume, _inline.swept_volume)",
    "vol": "cell volume",
    "mf": "out: mass flux per face (lines, NC + 1)",
    "ef": "out: internal-energy flux per face",
    "fv": "out: grid-form material volume flux per face (nmat, lines, NC + 1)",
    "fm": "out: grid-form material mass flux per face",
    "fe": "out: grid-form material energy flux per face",
    "pfm": "out: particle mass flux per material and face (for the books)",
    "edges": "node coordinates along the sweep (NC + 1)",
    "ocent": "the cell-centre coordinate across the sweep, per line",
    "owid": "the cell width across, per line",
    "odiv": "per line: what turns a box's area times owid into volume (the radius of the "
            "line's centre for the x sweep of an r-z grid, else 1)",
    "is_pmat": "per material: 1 if it is a particle material",
    "has_p": "work (lines, NC): bit m set where the cell holds particles of material m at "
             "the start of the sweep",
    "pband": "bit m set where material m lives on particles this step (everywhere under "
             "coverage all, the interface band under band)",
    "pV": "out (nmat, lines, NC): the particles' volume per material and cell after the sweep",
    "pM": "out: their mass",
    "pE": "out: their internal energy",
    "gone": "out: 1 where the particles there are deleted into the grid form (conflict a)",
    "ratio": "out: the particles' volume factor of the cell update (their material's final "
             "volume over pV; 0 where gone)",
    "hg": "the history's grid copy (nh, nmat, lines, NC), updated",
    "hf": "work: the history per face (nh, nmat, lines, NC + 1)",
    "hp": "work: the particles' history per cell (nh, nmat, lines, NC)",
    "hmax": "per history variable: 1 if combined by max, else mass-weighted",
}


cdef class SweepGrid:
    """The grid-side arrays of one sweep direction (SWEEP_ARRAYS gives each one's role), by
    keyword; axis 0: the x sweep (lines are rows, the particles' x along), 1: the y sweep (the
    transposed views, the particles' y along); radial: the sweep runs along an r-z grid's
    radius; ng: ghost layers; void_m: PIC's void, the hole whole particles leave (-1: none).
    `arrays` keeps what was given, by name."""

    def __init__(self, int axis, bint radial, int ng, int void_m=-1, **arrays):
        missing = set(SWEEP_ARRAYS) - set(arrays)
        extra = set(arrays) - set(SWEEP_ARRAYS)
        if missing or extra:
            raise TypeError(f"SweepGrid: missing {sorted(missing)}, unknown {sorted(extra)}")
        self.axis = axis
        self.radial = radial
        self.ng = ng
        self.void_m = void_m
        self.arrays = arrays
        a = arrays
        self.vf = a["vf"]; self.rho_m = a["rho_m"]; self.e_m = a["e_m"]
        self.rho = a["rho"]; self.e = a["e"]
        self.own = a["own"]; self.other = a["other"]; self.vol = a["vol"]
        self.mf = a["mf"]; self.ef = a["ef"]
        self.fv = a["fv"]; self.fm = a["fm"]; self.fe = a["fe"]; self.pfm = a["pfm"]
        self.edges = a["edges"]; self.ocent = a["ocent"]; self.owid = a["owid"]
        self.odiv = a["odiv"]
        self.is_pmat = a["is_pmat"]; self.has_p = a["has_p"]; self.pband = a["pband"]
        self.pV = a["pV"]; self.pM = a["pM"]; self.pE = a["pE"]
        self.gone = a["gone"]; self.ratio = a["ratio"]
        self.hg = a["hg"]; self.hf = a["hf"]; self.hp = a["hp"]; self.hmax = a["hmax"]


cdef class ParticleWork:
    """The particle kernels' scratch, allocated once (per cell and per thread) and grown with
    the particle store's capacity (per particle), so no kernel call allocates:
    start, cursor (cells + 1): the particles bucketed by cell (bucket_cells), order (capacity)
    their order; keys, dest, tmp (capacity): the face each new particle of a sweep came from and
    reorder_new's permutation; fstart (faces + 1): reorder_new's counts; avail, room, cls, onp, pmf:
    one row per thread (a block of lines), rows of at least 128 bytes so that two threads never
    write one cache line; base, end, cuts: the blocks' ranges; prev (3, nmat, lines): the
    previous cell's grid-form state on each line (_inline.grid_material); upx, upy (capacity),
    M, Px, Py (cells): _plagrange.move's velocities and momentum sums."""

    def __init__(self, int threads, int nmat, shape):
        cdef Py_ssize_t NY = shape[0], NX = shape[1]
        self.threads = threads
        self.start = np.zeros(NY * NX + 1, np.int32)
        self.cursor = np.zeros(NY * NX + 1, np.int32)
        self.fstart = np.zeros(max(NY * (NX + 1), NX * (NY + 1)) + 1, np.int32)
        self.avail = np.zeros((threads, max(16, nmat)))
        self.room = np.zeros((threads, max(16, nmat)))
        self.pmf = np.zeros((threads, max(16, nmat)))
        self.cls = np.zeros((threads, max(32, nmat)), np.int32)
        self.onp = np.zeros((threads, max(32, nmat)), np.int32)
        self.base = np.zeros(threads + 1, np.intp)
        self.end = np.zeros(threads, np.intp)
        self.cuts = np.zeros(threads + 1, np.intp)
        self.prev = np.zeros((3, nmat, max(NY, NX)))
        self.M = np.zeros((NY, NX))
        self.Px = np.zeros((NY, NX))
        self.Py = np.zeros((NY, NX))
        self.cap = 0
        self.reserve(1)

    cdef int reserve(self, Py_ssize_t cap) except -1:
        """Room for cap particles (only when the store grew: no allocation otherwise)."""
        if cap <= self.cap:
            return 0
        self.order = np.empty(cap, np.int32)
        self.keys = np.empty(cap, np.int32)
        self.dest = np.empty(cap, np.int32)
        self.tmp = np.empty(cap)
        self.upx = np.empty(cap)
        self.upy = np.empty(cap)
        self.cap = cap
        return 0


cdef void bucket_cells(int* pb, int* pa, Py_ssize_t n, Py_ssize_t NC, int[::1] start,
                       int[::1] order, int[::1] cursor) noexcept nogil:
    """Counting sort of particles by cell key pb * NC + pa: the particles of cell key c are
    order[start[c]:start[c+1]]. start and cursor have length (cell keys) + 1."""
    cdef Py_ssize_t p, c, nk = start.shape[0] - 1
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
    double* s      # centre coordinate along the sweep
    double* o      # the other coordinate
    double* ws     # box width along the sweep
    double* wo     # box width across
    double* st     # the box's strain across in the Lagrangian stage (first sweep)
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
    bint radial    # the sweep runs along the radius of an r-z grid (box_measure)
    bint first     # the first sweep of the step

# Relative round-off of volume sums: a split whose smaller part would be below SLIVER of the
# particle is not made (the particle goes whole), and what is left of a face's flux below
# SLIVER of it after a filling stage is round-off, not a volume to fill (it would make a
# daughter of ~1e-17 of a cell that merging cannot reach when alone in a cell). The volume
# mismatch, <= SLIVER of a flux, is absorbed by the cell update's normalisation (mass exact).
cdef double SLIVER = 1e-12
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


cdef inline double unfilled(double R, double F) noexcept nogil:
    """What is left of a face's flux F to fill: R, or 0 if it is only round-off of F."""
    return R if R > SLIVER * F else 0.0


cdef inline double _inside(double c, double lo, double hi) noexcept nogil:
    return lo if c < lo else (hi if c > hi else c)


cdef inline double _extend(bint radial, double a, double sgn, double m) noexcept nogil:
    """The end e of a box that starts at a and runs towards sgn with box_measure m."""
    cdef double q
    if not radial:
        return a + sgn * m
    q = a * a + sgn * 2.0 * m
    return sqrt(q) if q > 0.0 else 0.0


cdef inline Py_ssize_t spawn(Parts P, Py_ssize_t src, Py_ssize_t n, double vol, int cell,
                             double pos, double width, long* next_id) noexcept nogil:
    """A daughter of particle src: its state, volume vol, in cell `cell` of src's line, its
    box centred at pos with width `width` along the sweep (src's across); lineage = the
    original mother's id."""
    P.s[n] = pos
    P.ws[n] = width
    P.o[n] = P.o[src]
    P.wo[n] = P.wo[src]
    P.st[n] = P.st[src]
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


cdef inline double beyond(Parts P, Py_ssize_t p, double edge, double sgn) noexcept nogil:
    """The volume of particle p's box beyond the face at edge (on the side sgn points to): its
    volume times the box's measure there over the whole; in the first sweep divided by the
    box's strain across (the face's flux is the volume its own motion sweeps at the height it
    had before the Lagrangian stage; docs/method.md). At most the particle's volume."""
    cdef double a = P.s[p] - 0.5 * P.ws[p], b = P.s[p] + 0.5 * P.ws[p], f, tot
    if sgn > 0.0:
        if b <= edge:
            return 0.0
        if a >= edge:
            f = 1.0
        else:
            tot = box_measure(P.radial, a, b)
            f = box_measure(P.radial, edge, b) / tot if tot > 0.0 else 1.0
    else:
        if a >= edge:
            return 0.0
        if b <= edge:
            f = 1.0
        else:
            tot = box_measure(P.radial, a, b)
            f = box_measure(P.radial, a, edge) / tot if tot > 0.0 else 1.0
    if P.first and P.st[p] > 0.0:
        f = f / P.st[p]
    if f > 1.0:
        f = 1.0
    return f * P.vol[p]


cdef inline Py_ssize_t give(Parts P, Py_ssize_t p, double v, int A, double lo, double hi,
                            double sgn, Py_ssize_t n, long* next_id) noexcept nogil:
    """Volume v of particle p over the face into cell A ([lo, hi] along the sweep): the
    leading part of its box (towards sgn) with that share of its volume becomes a daughter in
    A (the two pieces keep the box's first moment; the daughter's centre is kept inside A);
    if v is all of p (to round-off), p goes over whole, where it is. Returns the count."""
    cdef double a, b, c, keep
    if v >= P.vol[p] * (1.0 - SLIVER):
        P.pa[p] = A
        return n
    a = P.s[p] - 0.5 * P.ws[p]
    b = P.s[p] + 0.5 * P.ws[p]
    keep = (P.vol[p] - v) / P.vol[p]
    if sgn > 0.0:
        c = box_cut(P.radial, a, b, keep)
        n = spawn(P, p, n, v, A, _inside(0.5 * (c + b), lo, hi), b - c, next_id)
        P.s[p] = 0.5 * (a + c)
        P.ws[p] = c - a
    else:
        c = box_cut(P.radial, a, b, 1.0 - keep)
        n = spawn(P, p, n, v, A, _inside(0.5 * (a + c), lo, hi), c - a, next_id)
        P.s[p] = 0.5 * (c + b)
        P.ws[p] = b - c
    P.vol[p] -= v
    return n


cdef inline double take_nearest(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1,
                                int D, int A, int mats, double edge, double dlo, double dhi,
                                double alo, double ahi, double need, double sgn,
                                Py_ssize_t* n, long* next_id, double* pmf,
                                double* eflux) noexcept nogil:
    """Fill `need` volume from D's particles of the materials whose bits are set in mats,
    the box whose leading end is nearest the face first: a slab of its leading side with the
    volume still needed goes against the face into A ([alo, ahi]), and what is left of the
    box steps back by as much as keeps the pair's first moment (inside D, [dlo, dhi]); a
    particle smaller than what is left goes over whole, where it is. Returns the volume still
    missing."""
    cdef Py_ssize_t q, best
    cdef double d, dbest, v, a, b, c, e2, old, new, keep
    while need > 0.0:
        best = -1
        dbest = 1e300
        for q in range(b0, b1):
            if P.pa[order[q]] != D or P.vol[order[q]] <= 0.0:
                continue
            if not (mats >> P.mat[order[q]]) & 1:
                continue
            d = fabs(P.s[order[q]] + sgn * 0.5 * P.ws[order[q]] - edge)
            if d < dbest:
                dbest = d
                best = order[q]
        if best < 0:
            break
        if P.vol[best] <= need * (1.0 + SLIVER):
            v = P.vol[best]
            P.pa[best] = A
        else:
            v = need
            a = P.s[best] - 0.5 * P.ws[best]
            b = P.s[best] + 0.5 * P.ws[best]
            keep = (P.vol[best] - v) / P.vol[best]
            if sgn > 0.0:
                c = box_cut(P.radial, a, b, keep)
                e2 = _extend(P.radial, edge, 1.0, box_measure(P.radial, c, b))
                old = 0.5 * (c + b)
                new = 0.5 * (edge + e2)
                n[0] = spawn(P, best, n[0], v, A, _inside(new, alo, ahi), e2 - edge, next_id)
                P.s[best] = 0.5 * (a + c)
                P.ws[best] = c - a
            else:
                c = box_cut(P.radial, a, b, 1.0 - keep)
                e2 = _extend(P.radial, edge, -1.0, box_measure(P.radial, a, c))
                old = 0.5 * (a + c)
                new = 0.5 * (e2 + edge)
                n[0] = spawn(P, best, n[0], v, A, _inside(new, alo, ahi), edge - e2, next_id)
                P.s[best] = 0.5 * (c + b)
                P.ws[best] = b - c
            P.vol[best] -= v
            P.s[best] = _inside(P.s[best] - v * (new - old) / P.vol[best], dlo, dhi)
        pmf[P.mat[best]] += sgn * P.rho[best] * v
        eflux[0] += sgn * P.rho[best] * v * P.e[best]
        need -= v
    return need if need > 0.0 else 0.0


cdef inline double cross_fill(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1, int D,
                              int A, int* onp, double edge, double alo, double ahi,
                              double need, double sgn, bint split, bint grow, Py_ssize_t* n,
                              long* next_id, double* pmf, double* eflux) noexcept nogil:
    """D's particles (of the materials onp marks) whose boxes reach beyond the face fill
    `need` with the parts beyond (beyond()). split (MPM): if those carry more, every one gives
    the same share of its part (pro rata); if less and `grow` (D holds no grid material to
    fill the rest), every one gives as much more, up to all of itself; each gives the leading
    part of its box (give()). Not split (PIC): the particles whose centre is beyond the face go
    over whole. Returns the volume still missing (never below 0)."""
    cdef Py_ssize_t q, p
    cdef double S = 0.0, ratio = 1.0, v, given = 0.0
    if need <= 0.0:
        return need
    if not split:
        for q in range(b0, b1):
            p = order[q]
            if P.pa[p] == D and P.vol[p] > 0.0 and onp[P.mat[p]] and \
                    ((sgn > 0.0 and P.s[p] > edge) or (sgn < 0.0 and P.s[p] < edge)):
                v = P.vol[p]
                P.pa[p] = A
                given += v
                pmf[P.mat[p]] += sgn * P.rho[p] * v
                eflux[0] += sgn * P.rho[p] * v * P.e[p]
        return need - given if given < need else 0.0
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] == D and P.vol[p] > 0.0 and onp[P.mat[p]]:
            S += beyond(P, p, edge, sgn)
    if S <= 0.0:
        return need
    if split and (S > need * (1.0 + SLIVER) or (grow and S < need)):
        ratio = need / S
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] != D or P.vol[p] <= 0.0 or not onp[P.mat[p]]:
            continue
        v = beyond(P, p, edge, sgn)
        if v <= 0.0:
            continue
        v = v * ratio
        if v > P.vol[p] * (1.0 - SLIVER):
            v = P.vol[p]
        n[0] = give(P, p, v, A, alo, ahi, sgn, n[0], next_id)
        given += v
        pmf[P.mat[p]] += sgn * P.rho[p] * v
        eflux[0] += sgn * P.rho[p] * v * P.e[p]
    if given >= need:
        return 0.0
    return need - given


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
    cdef Parts P = _parts(parts, grid.axis, grid.radial, first, &work.keys[0])
    cdef double[:, :, :] pV = grid.pV, pM = grid.pM, pE = grid.pE, ratio = grid.ratio
    cdef int[:, :, :] gone = grid.gone
    cdef double[:, :, :, :] hp = grid.hp
    cdef int[:, :] has_p = grid.has_p
    cdef int[::1] hmax = grid.hmax
    cdef Py_ssize_t* base = &work.base[0]
    cdef Py_ssize_t* end = &work.end[0]
    cdef Py_ssize_t* cuts = &work.cuts[0]
    with nogil:
        bucket_cells(P.pb, P.pa, n, NC, work.start, work.order, work.cursor)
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
            end[0] = _faces(P, grid, work, 0, first, order, method, r0, r1, n, next_id, along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                end[blk] = _faces(P, grid, work, blk, first, order, method, cuts[blk],
                                  cuts[blk + 1], base[blk], next_id + base[blk] - n, along)
        nn = n
        for blk in range(nb):
            _move(P, base[blk], nn, end[blk] - base[blk])
            nn += end[blk] - base[blk]
        if nn > n and (nb > 1 or not along):
            reorder_new(P, n, nn, next_id, NL * (NC + 1), work)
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
                    gone[m, r, j] = 0
                    for v in range(nh):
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
            _cells(grid, work.prev, first, method, r0, r1, along)
        else:
            for blk in prange(nb, num_threads=nb, schedule="static"):
                _cells(grid, work.prev, first, method, cut(r0, r1, blk, nb),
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
    return nn, nid


cdef Parts _parts(ParticleArrays A, int axis, bint radial, bint first, int* keys) noexcept:
    """The sweep's view of the particles: along the sweep x (axis 0) or y (axis 1)."""
    cdef Parts P
    if axis == 0:
        P.s = &A.x[0]; P.o = &A.y[0]; P.ws = &A.wx[0]; P.wo = &A.wy[0]; P.st = &A.sy[0]
        P.pa = &A.pi[0]; P.pb = &A.pk[0]
    else:
        P.s = &A.y[0]; P.o = &A.x[0]; P.ws = &A.wy[0]; P.wo = &A.wx[0]; P.st = &A.sx[0]
        P.pa = &A.pk[0]; P.pb = &A.pi[0]
    P.mat = &A.mat[0]
    P.vol = &A.vol[0]; P.rho = &A.rho[0]; P.e = &A.e[0]; P.pid = &A.pid[0]; P.lin = &A.lin[0]
    P.nh = A.nh
    P.hs = A.h.shape[1]
    P.h = &A.h[0, 0] if A.nh > 0 else NULL
    P.key = keys
    P.radial = radial
    P.first = first
    return P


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
    cdef double f, F, sgn, edge, pvD, R, e2, dlo, dhi, alo, ahi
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
                    cap_to(&fm[m, r, j], &fe[m, r, j], rho_m[m, r, D] * vf[m, r, D] * pvD - taken)
                mf[r, j] += fm[m, r, j]
                ef[r, j] += fe[m, r, j]
                if is_pmat[m] and fm[m, r, j] != 0.0:
                    for v in range(nh):
                        hf[v, m, r, j] = (hg[v, m, r, D] if hmax[v]
                                          else fm[m, r, j] * hg[v, m, r, D])
                if is_pmat[m] and (pband[r, A] >> m) & 1 and fm[m, r, j] != 0.0:
                    # conflict (b) (§6): grid-form material entering a cell where it is on
                    # particles becomes a particle there, with the flux's volume and the
                    # donor's state: a box against the face, the cell's width across
                    e2 = _extend(P.radial, edge, sgn, fabs(fv[m, r, j]) / (owid[r] * odiv[r]))
                    P.s[nn] = _inside(0.5 * (edge + e2), alo, ahi)
                    P.ws[nn] = fabs(e2 - edge)
                    P.o[nn] = ocent[r]
                    P.wo[nn] = owid[r]
                    P.st[nn] = 1.0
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
                        _grid_history(hg, hf, hp, hmax, nh, m, r, j, M0, mmm,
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


cdef void _move(Parts P, Py_ssize_t src, Py_ssize_t dst, Py_ssize_t cnt) noexcept nogil:
    """Particles [src, src + cnt) to [dst, dst + cnt), dst <= src (all fields, history, keys)."""
    cdef Py_ssize_t q, v
    if dst == src:
        return
    for q in range(cnt):
        P.s[dst + q] = P.s[src + q]
        P.o[dst + q] = P.o[src + q]
        P.ws[dst + q] = P.ws[src + q]
        P.wo[dst + q] = P.wo[src + q]
        P.st[dst + q] = P.st[src + q]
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


cdef void reorder_new(Parts P, Py_ssize_t n, Py_ssize_t nn, long next_id, Py_ssize_t nkeys,
                      ParticleWork W) noexcept nogil:
    """Put the particles [n, nn) a sweep made in the order of their faces' keys (stable: in
    the order each face made them) and number them from next_id in that order: the order and
    ids a line-by-line walk gives. W.fstart (nkeys + 1), dest, tmp: work."""
    cdef Py_ssize_t k, p, q, cnt = nn - n, v
    cdef int[::1] start = W.fstart
    cdef int* dest = &W.dest[0]
    cdef void* tmp = &W.tmp[0]  # room for one field of any of the types
    for k in range(nkeys + 1):
        start[k] = 0
    for p in range(n, nn):
        start[P.key[p] + 1] += 1
    for k in range(nkeys):
        start[k + 1] += start[k]
    for p in range(n, nn):
        dest[p - n] = start[P.key[p]]
        start[P.key[p]] += 1
    _permute(P.s + n, cnt, dest, <double*> tmp)
    _permute(P.o + n, cnt, dest, <double*> tmp)
    _permute(P.ws + n, cnt, dest, <double*> tmp)
    _permute(P.wo + n, cnt, dest, <double*> tmp)
    _permute(P.st + n, cnt, dest, <double*> tmp)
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
