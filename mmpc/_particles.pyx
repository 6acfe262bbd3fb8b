# The particle kernels' shared types (docs/method.md, "Particles as boxes"): the particle
# record's arrays as the kernels take them (ParticleArrays; the record's fields are declared
# once, mmpc/particles.py RECORD), the sweep's grid-side arrays of one direction (SweepGrid,
# SWEEP_ARRAYS), the kernels' scratch (ParticleWork) and the particles bucketed by cell
# (bucket_cells). Declared in _particles.pxd; _psweep, _pmerge and _plagrange cimport them.
#
# Particles are a struct of arrays: x, y (centre), wx, wy (the widths of the box the particle
# stands for), sx, sy (the boxes' strain in this step's Lagrangian stage), pk, pi (cell row and
# column, ghost-layer indices as the grid), mat, vol, rho, e, pid (id), lin (lineage: the
# original mother's id, or -1 for a particle that is nobody's daughter), seq (its place in the
# store's order: the id it was made with).

from libc.string cimport memmove

import numpy as np


# "no value yet" of a max-combined history variable, below any value one takes (the combine by
# max starts from it; mmpc.solver and mmpc.particles use it too): _particles.pxd, no_value()
NO_VALUE = no_value()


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
        self.seq = store.seq
        self.h = store.h
        self.cap = self.vol.shape[0]
        self.nh = self.h.shape[0]


def keep_where(ParticleArrays A, Py_ssize_t n, const unsigned char[::1] mask):
    """Keep the particles p < n where mask[p] (ParticleStore.keep): each kept one moves down
    over those not kept, every field and its history, in order. Returns how many are kept."""
    cdef Py_ssize_t p, k = 0, v
    if mask.shape[0] < n:
        raise ValueError(f"keep_where: a mask of {mask.shape[0]} for {n} particles")
    with nogil:
        for p in range(n):
            if not mask[p]:
                continue
            if k != p:
                A.x[k] = A.x[p]
                A.y[k] = A.y[p]
                A.wx[k] = A.wx[p]
                A.wy[k] = A.wy[p]
                A.sx[k] = A.sx[p]
                A.sy[k] = A.sy[p]
                A.vol[k] = A.vol[p]
                A.rho[k] = A.rho[p]
                A.e[k] = A.e[p]
                A.pk[k] = A.pk[p]
                A.pi[k] = A.pi[p]
                A.mat[k] = A.mat[p]
                A.pid[k] = A.pid[p]
                A.lin[k] = A.lin[p]
                A.seq[k] = A.seq[p]
                for v in range(A.nh):
                    A.h[v, k] = A.h[v, p]
            k += 1
    return k


ctypedef fused column:
    double
    int
    long


cdef void _merge_column(column* a, Py_ssize_t L, Py_ssize_t k, const Py_ssize_t* pos,
                        column* tail) noexcept nogil:
    """merge_runs on one column: tail element j (of k, after the L of the prefix) goes before
    the prefix's element pos[j]; each stretch of the prefix moves up once, by the tail's
    elements placed before it."""
    cdef Py_ssize_t j, lo, hi = L
    for j in range(k):
        tail[j] = a[L + j]
    for j in range(k - 1, -1, -1):
        lo = pos[j]
        if hi > lo:
            memmove(&a[lo + j + 1], &a[lo], (hi - lo) * sizeof(column))
        a[lo + j] = tail[j]
        hi = lo


def merge_runs(ParticleArrays A, Py_ssize_t L, Py_ssize_t n, const Py_ssize_t[::1] pos):
    """Put particles [L, n) among [0, L) (two runs, each in the order wanted): particle L + j
    goes before the prefix's particle pos[j] (pos non-decreasing, at most L), every field of
    the record and the history moved. Moves the particles after pos[0] once each (an ordering
    that a permutation of the whole store would also give, at a fraction of its traffic)."""
    cdef Py_ssize_t k = n - L, j, v
    if pos.shape[0] != k or not 0 <= L <= n <= A.cap:
        raise ValueError(f"merge_runs: {pos.shape[0]} places for particles [{L}, {n})")
    for j in range(k):
        if not (0 <= pos[j] <= L and (j == 0 or pos[j - 1] <= pos[j])):
            raise ValueError("merge_runs: the places are not in order within [0, L]")
    if k == 0:
        return
    cdef double[::1] fd = np.empty(k)
    cdef int[::1] fi = np.empty(k, np.intc)
    cdef long[::1] fl = np.empty(k, np.int_)
    cdef const Py_ssize_t* at = &pos[0]
    with nogil:
        _merge_column(&A.x[0], L, k, at, &fd[0])
        _merge_column(&A.y[0], L, k, at, &fd[0])
        _merge_column(&A.wx[0], L, k, at, &fd[0])
        _merge_column(&A.wy[0], L, k, at, &fd[0])
        _merge_column(&A.sx[0], L, k, at, &fd[0])
        _merge_column(&A.sy[0], L, k, at, &fd[0])
        _merge_column(&A.vol[0], L, k, at, &fd[0])
        _merge_column(&A.rho[0], L, k, at, &fd[0])
        _merge_column(&A.e[0], L, k, at, &fd[0])
        _merge_column(&A.pk[0], L, k, at, &fi[0])
        _merge_column(&A.pi[0], L, k, at, &fi[0])
        _merge_column(&A.mat[0], L, k, at, &fi[0])
        _merge_column(&A.pid[0], L, k, at, &fl[0])
        _merge_column(&A.lin[0], L, k, at, &fl[0])
        _merge_column(&A.seq[0], L, k, at, &fl[0])
        for v in range(A.nh):
            _merge_column(&A.h[v, 0], L, k, at, &fd[0])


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
    "pV": "work (nmat, lines, NC): the particles' volume per material and cell after the "
          "sweep; zero where no particle is when the sweep starts and when it returns (it "
          "clears its particles' cells)",
    "pM": "work: their mass (as pV)",
    "pE": "work: their internal energy (as pV)",
    "gone": "work: 1 where the particles there are deleted into the grid form (conflict a; "
            "as pV)",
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
        self.mats = Materials(a["vf"], a["rho_m"], a["e_m"], a["rho"], a["e"])
        self.faces = SweepFaces(a["own"], a["other"], a["mf"], a["ef"], a["fv"], a["fm"],
                                a["fe"])


cdef class ParticleWork:
    """The particle kernels' scratch, allocated once (per cell and per thread) and grown with
    the particle store's capacity (per particle), so no kernel call allocates:
    start, cursor (cells + 1): the particles bucketed by cell (bucket_cells), order (capacity)
    their order; keys, dest, tmp (capacity): the face each new particle of a sweep came from and
    reorder_new's permutation (keys: the merge's list of a material's particles in a cell);
    roots (capacity): each particle's lineage in the merge; gnext, gfirst (capacity): the next
    and the first piece of its lineage in its cell (_pmerge._link_lineages); fstart (faces +
    1): reorder_new's counts; avail, room, cls, onp, pmf: one row per thread (a block of
    lines), rows of at least 128 bytes so that two threads never write one cache line; base,
    end, cuts: the blocks' ranges; prev (3, nmat, lines): the
    previous cell's grid-form state on each line (_inline.grid_material); glines (lines): the
    particle sweep's lines that go by the grid sweep (_psweep.grid_lines); upx, upy (capacity),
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
        self.glines = np.zeros(max(NY, NX), np.int32)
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
        self.roots = np.empty(cap, np.int64)
        self.gnext = np.empty(cap, np.int32)
        self.gfirst = np.empty(cap, np.int32)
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


