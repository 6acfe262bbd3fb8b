"""One rank's part of a run (Solver.domain): its block of the grid, its neighbours through the
Cartesian communicator, and the run's collective operations: the global time step, the books
of the open sides, the halo exchange, the totals (the whole grid's sums, one per-cell array at
a time on rank 0) and the whole grid's fields on rank 0 for the case's analysis (those it
reads) and for the Result, so that they are the one process's bit for bit.

With one process the decomposition is 1 x 1: the block is the whole grid, every side is the
domain's, nothing is exchanged and every reduction is the value itself."""
from __future__ import annotations

import copy

import numpy as np

from ..geometry import Geometry, ghosts
from .communicator import each, world
from .decomposition import Blocks, layout
from .exchange import exchange


class Domain:
    """scene, ranks = (px, py) asked for (either may be None) or None: chosen."""

    def __init__(self, scene, ranks=None):
        w = world()
        self.scene = scene
        self.rank, self.size = w.rank, w.size
        self.px, self.py = layout(scene, w.size, ranks)
        self.blocks = Blocks.of(scene.grid.nx, scene.grid.ny, self.px, self.py)
        self.block = self.blocks.block(self.rank)
        self.physical = self.blocks.physical(self.rank)
        self.whole = w.size == 1
        self.root = w.root
        self.cart = None
        self.neighbours = (None,) * 4
        if w.comm is not None:
            self.cart = w.comm.Create_cart([self.py, self.px], periods=[False, False],
                                           reorder=False)
            from mpi4py import MPI
            ybelow, yabove = self.cart.Shift(0, 1)
            xleft, xright = self.cart.Shift(1, 1)
            self.neighbours = tuple(None if r == MPI.PROC_NULL else r
                                    for r in (xleft, xright, ybelow, yabove))
            if self.size == 1:
                self.cart = None  # mpiexec -n 1: nothing to exchange or reduce

    def geometry(self):
        """This rank's block's Geometry (the whole grid's with one process)."""
        return Geometry(self.scene.grid, None if self.whole else self.block,
                        ghosts=ghosts(self.scene))

    def owned_cells(self):
        """The cells of the whole grid's interior in this block's arrays: its own and, on the
        sides with a neighbour, the ghost layers that are the neighbour's cells (one process:
        the interior)."""
        G = ghosts(self.scene)
        k0, i0, ny, nx = self.block
        left, right, bottom, top = self.physical
        return (slice(G if bottom else 0, G + ny if top else ny + 2 * G),
                slice(G if left else 0, G + nx if right else nx + 2 * G))

    # ------------------------------------------------------------ the state of a block
    def local(self, state):
        """This rank's block of a whole-grid state (a checkpoint's, or one given), ghosts
        included (those inside the grid are the neighbours' cells); the state itself with one
        process. The books are the run's; the kinetic-energy floor's sum, kept per rank, starts
        on rank 0."""
        if self.whole:
            return state
        from ..state import State
        k0, i0, ny, nx = self.block
        s = State(self.scene, paint=False, geom=self.geometry())
        G = s.geom.G
        C = (slice(k0, k0 + ny + 2 * G), slice(i0, i0 + nx + 2 * G))
        N = (slice(k0, k0 + ny + 2 * G + 1), slice(i0, i0 + nx + 2 * G + 1))
        for f in ("rho", "e", "p", "cs", "q"):
            getattr(s, f)[...] = getattr(state, f)[C]
        for f in ("ux", "uy"):
            getattr(s, f)[...] = getattr(state, f)[N]
        if state.nmat > 1:
            for f in ("vf", "rho_m", "e_m"):
                getattr(s, f)[...] = getattr(state, f)[(slice(None),) + C]
        if hasattr(state, "pband"):
            s.pband[...] = state.pband[C]
        if hasattr(state, "p0"):
            s.p0 = state.p0[C].copy()
        s.t, s.step, s.dt_prev = state.t, state.step, state.dt_prev
        s.books = copy.deepcopy(state.books)
        if not self.root:
            s.books.ke_floor_added = 0.0
        return s

    def _pieces(self, rank, cells: bool):
        return given(self.blocks, rank, cells, ghosts(self.scene))

    def gather(self, state):
        """The whole grid's state on rank 0 (None on the others; the state itself with one
        process): every block's fields (and band marks, initial pressure) in place, the books
        with the ranks' kinetic-energy floor sums added in rank order. Each rank sends its
        fields one by one from its own arrays (no copy of its block); rank 0 receives one field
        of one block at a time. Collective."""
        if self.whole:
            return state
        from ..state import State
        floor = self._floor(state)
        if not self.root:
            for name in gathered_names(state):
                self._gather_field(state, name)
            return None
        g = State(self.scene, paint=False)
        if hasattr(state, "p0"):
            g.p0 = np.zeros_like(g.rho)
        for name in gathered_names(state):
            self._gather_field(state, name, field_arrays(g, name, sent=False))
        g.t, g.step, g.dt_prev = state.t, state.step, state.dt_prev
        g.books = run_books(state, floor)
        return g

    def _floor(self, state):
        """The ranks' kinetic-energy floor sums added in rank order, on rank 0 (None on the
        others). Collective."""
        every = self.cart.gather(state.books.ke_floor_added, root=0)
        if not self.root:
            return None
        floor = 0.0
        for f in every:
            floor += f
        return floor

    def _gather_field(self, state, name, into=None):
        """One field (gathered_names) of every block in place in `into`, rank 0's arrays of
        the whole grid's field (field_arrays); the other ranks send theirs. Collective."""
        mine = field_arrays(state, name)
        if not self.root:
            for a in mine:
                self.cart.Send(np.ascontiguousarray(a), dest=0, tag=21)
            return
        cells = name not in NODE_FIELDS
        e, G = (0 if cells else 1), ghosts(self.scene)
        for r in range(self.size):
            ny, nx = self.blocks.block(r)[2:]
            loc, glob = self._pieces(r, cells)
            for a, m in zip(into, mine):
                if r == 0:
                    a[glob] = m[loc]
                    continue
                buf = np.empty((ny + 2 * G + e, nx + 2 * G + e))
                self.cart.Recv(buf, source=r, tag=21)
                a[glob] = buf[loc]

    def analysed(self, solver, fn):
        """fn(the whole run) on rank 0 reading the whole grid's fields as it needs them: each
        field is gathered when fn first reads it (rank 0 names it, every other rank sends its
        block's), and the particles when it first reads solver.part, so rank 0 holds what fn
        reads and nothing else; fn's value on rank 0, None on the others. fn keeps no field
        to read later (one not read by its return is refused). With one process fn(solver).
        Collective."""
        if self.whole:
            return fn(solver)
        state = solver.state
        floor = self._floor(state)
        from .gathered import PARTICLES, Gathered, LazyRun
        if not self.root:
            while (name := self.cart.bcast(None, root=0)) is not None:
                if name == PARTICLES:
                    from .particles import gathered
                    gathered(solver)
                else:
                    self._gather_field(state, name)
            return None
        g = Gathered(self, state, floor)
        try:
            return fn(LazyRun(solver, g))
        finally:
            g.close()
            self.cart.bcast(None, root=0)  # (the others stop sending)

    def on_root(self, solver, fn, lazy=False):
        """fn(the whole run) on rank 0, its value on every rank (pickled: not in the step).
        lazy: the fields gathered as fn reads them (`analysed`: fn keeps no field beyond its
        call), else the whole state first. fn raising on rank 0 raises on every rank (each),
        so that none waits for it. With one process fn(solver). Collective."""
        if self.whole:
            return fn(solver)

        def on_rank():
            if lazy:
                return self.analysed(solver, fn)
            v = self.view(solver)
            return fn(v) if v is not None else None
        return self.each(on_rank)[0]

    def view(self, solver):
        """The whole run as rank 0 sees it (a WholeRun over the gathered state), None on the
        other ranks; the solver itself with one process. Collective."""
        if self.whole:
            return solver
        g = self.gather(solver.state)
        part = None
        if solver.part is not None:
            from .particles import gathered
            part = gathered(solver)
        return WholeRun(solver, g, part) if g is not None else None

    def each(self, fn):
        """fn() on every rank, the values of every rank in rank order on every rank; a failure
        on any rank raised on every rank (communicator.each). Collective."""
        return each(fn, self.cart) if self.cart is not None else [fn()]

    # ------------------------------------------------------------ reductions in the step
    def global_dt(self, solver, dt):
        """The run's stable dt: the smallest of the ranks', and what limited it (its cell in
        the whole grid's indices; of equal limits the first in row order, as one process
        finds it)."""
        if self.whole:
            return dt
        c = solver.dt_control_last
        k0, i0 = self.block[0], self.block[1]
        from .. import _lagrange
        names = list(_lagrange.DT_CONTROL_NAMES.values())
        mine = np.array([dt, -1.0, 0.0, 0.0] if c is None else
                        [dt, float(names.index(c[0])), float(c[1] + k0), float(c[2] + i0)])
        every = np.empty((self.size, 4))
        self.cart.Allgather(mine, every)
        j = min(range(self.size), key=lambda r: (every[r, 0], every[r, 2], every[r, 3]))
        if every[j, 1] >= 0:
            solver.dt_control_last = (names[int(every[j, 1])], int(every[j, 2]), int(every[j, 3]))
        return float(every[j, 0])

    def cell_sum(self, cells) -> float:
        """float(np.sum) over the whole grid of a per-cell array of this block's interior
        cells, as one process sums it (bit for bit): rank 0 puts the blocks' cells in place in
        one array of the grid's cells (the only whole-grid array this holds) and sums it; the
        value on every rank. Collective (the totals and the masses at the start)."""
        if self.whole:
            return float(np.sum(cells))
        mine = np.ascontiguousarray(cells, dtype=float)
        if not self.root:
            self.cart.Send(mine, dest=0, tag=22)
            return float(self.cart.bcast(None, root=0))
        whole = np.empty((self.scene.grid.ny, self.scene.grid.nx))
        for r in range(self.size):
            k0, i0, ny, nx = self.blocks.block(r)
            if r == 0:
                whole[k0:k0 + ny, i0:i0 + nx] = mine
            else:
                buf = np.empty((ny, nx))
                self.cart.Recv(buf, source=r, tag=22)
                whole[k0:k0 + ny, i0:i0 + nx] = buf
        return float(self.cart.bcast(float(np.sum(whole)), root=0))

    def extremes(self, lo: float, hi: float):
        """(the smallest lo, the largest hi) over the ranks, as np.min and np.max take them
        (a NaN anywhere is the result)."""
        if self.whole:
            return lo, hi
        every = np.array(self.cart.allgather((lo, hi)))
        return float(np.min(every[:, 0])), float(np.max(every[:, 1]))

    def all(self, ok: bool) -> bool:
        """True on every rank when it is true on every rank (a non-finite field anywhere
        stops every rank)."""
        if self.whole:
            return ok
        from mpi4py import MPI
        return bool(self.cart.allreduce(bool(ok), op=MPI.LAND))

    def side_sums(self, items):
        """arr.sum(axis) over the whole domain's side, for each (side, arr, axis) of items,
        arr: (nm, rows) of this block's faces on that side (ignored off it): the rows of every
        rank along the side in the grid's order, summed as one process sums them (bit for
        bit). One gather for all of them. Collective."""
        if self.whole:
            return [arr.sum(axis=axis) for _, arr, axis in items]
        counts = np.zeros((self.size, len(items)), np.int64)
        for r in range(self.size):
            ny, nx = self.blocks.block(r)[2:]
            physical = self.blocks.physical(r)
            for j, (side, arr, _) in enumerate(items):
                if physical[side]:
                    counts[r, j] = arr.shape[0] * (ny if side < 2 else nx)
        mine = [np.ascontiguousarray(arr.T).ravel() for side, arr, _ in items
                if self.physical[side]]
        whole = np.empty(int(counts.sum()))
        self.cart.Allgatherv(np.concatenate(mine) if mine else np.empty(0),
                             [whole, counts.sum(axis=1)])
        starts = np.concatenate([[0], np.cumsum(counts.ravel())])[:-1].reshape(counts.shape)
        out = []
        for j, (side, arr, axis) in enumerate(items):
            rows = np.concatenate([whole[starts[r, j]:starts[r, j] + counts[r, j]]
                                   for r in range(self.size)])
            out.append(np.ascontiguousarray(rows.reshape(-1, arr.shape[0]).T).sum(axis=axis))
        return out


def given(blocks, rank, cells: bool, G: int):
    """(local, whole): the part of a rank's block, in its own arrays and in the whole grid's,
    that it gives the whole state: its interior and the ghost layers on the domain's sides (an
    edge node shared with a neighbour is given by the block above or to the right of it). The
    parts of all ranks tile the whole grid's arrays, ghosts included (G layers), once."""
    k0, i0, ny, nx = blocks.block(rank)
    left, right, bottom, top = blocks.physical(rank)
    e = 0 if cells else 1
    r0, r1 = (0 if bottom else G), (ny + e + 2 * G if top else G + ny)
    c0, c1 = (0 if left else G), (nx + e + 2 * G if right else G + nx)
    return (slice(r0, r1), slice(c0, c1)), (slice(k0 + r0, k0 + r1), slice(i0 + c0, i0 + c1))


NODE_FIELDS = ("ux", "uy")  # of State.FIELDS, the node arrays (the others are cells')
MATERIAL_FIELDS = ("vf", "rho_m", "e_m")  # (nmat, cells), their own arrays with several


def gathered_names(state):
    """The fields of a state the gather puts together, in its order: the cells' (with several
    materials each material's), a particle run's band marks, a history's initial pressure,
    the nodes'."""
    return (["rho", "e", "p", "cs", "q"] + (list(MATERIAL_FIELDS) if state.nmat > 1 else [])
            + [n for n in ("pband", "p0") if hasattr(state, n)] + list(NODE_FIELDS))


def run_books(state, floor):
    """The run's books from a rank's (every rank holds them) with the ranks' floor sum."""
    books = copy.deepcopy(state.books)
    books.ke_floor_added = floor
    return books


def field_arrays(state, name, sent=True):
    """The arrays of one gathered field of a state: one, or one per material; the band marks
    sent as doubles (small integers, exact), received into the whole state's own."""
    a = getattr(state, name)
    if name in MATERIAL_FIELDS:
        return [a[m] for m in range(state.nmat)]
    return [a.astype(float) if sent and name == "pband" else a]


# beside State.FIELDS, the checkpoint's per-cell arrays a piece holds for its block
CELL_EXTRAS = ("_pband", "_p0", "p_hg")


def assemble(scene, px, py, piece, block=None, root=True):
    """The whole grid's checkpoint arrays (State.checkpoint's schema, and the particle store's)
    from the pieces of a run on px x py ranks, piece(r) giving rank r's arrays (read one at a
    time): every field as `given` tiles it (interior and the domain's ghost layers), the books
    rank 0's (every rank holds the run's), the ranks' kinetic-energy floor sums added in rank
    order, as gather adds them; the particles every piece's, in the run's order (seq), their
    cells in the whole grid's indices. block = (k0, i0, ny, nx): only that block's part, ghosts
    included (a rank's piece on another decomposition: no rank holds the whole grid), its
    particles those in its cells, its floor sum the run's on the root rank and 0 on the others,
    as Domain.local gives them."""
    from ..state import State
    blocks = Blocks.of(scene.grid.nx, scene.grid.ny, px, py)
    G = ghosts(scene)
    k0, i0, ny, nx = block if block is not None else (0, 0, scene.grid.ny, scene.grid.nx)
    out, floor, parts = None, 0.0, []
    tiled = None
    for r in range(px * py):
        a = piece(r)
        if out is None:
            tiled = State.FIELDS + tuple(k for k in CELL_EXTRAS if k in a)
            out = {k: np.array(v) for k, v in a.items()
                   if k not in tiled and not k.startswith("p_")}
            for k in tiled:
                e = 1 if k in NODE_FIELDS else 0
                out[k] = np.zeros(a[k].shape[:-2] + (ny + 2 * G + e, nx + 2 * G + e),
                                  a[k].dtype)
        for k in tiled:
            loc, glob = given(blocks, r, k not in NODE_FIELDS, G)
            dst, src = _overlap(glob, loc, (k0, i0), out[k].shape[-2:])
            if dst is not None:
                out[k][(Ellipsis,) + dst] = a[k][(Ellipsis,) + src]
        if "p_x" in a:
            rk0, ri0 = blocks.block(r)[:2]
            parts.append(moved_particles(a, rk0 - k0, ri0 - i0, (G, G + ny, G, G + nx)))
        floor += float(a["_ke_floor"])
    if parts:
        out.update(in_seq_order(parts))
    out["_ke_floor"] = np.float64(floor if root else 0.0)
    return out


def moved_particles(a, dk, di, window):
    """A piece's particle arrays (p_*, but p_hg) with their cells moved by (dk, di) rows and
    columns, only those whose cell falls in window = (k0, k1, i0, i1) of the new indices."""
    pk, pi = a["p_pk"] + dk, a["p_pi"] + di
    keep = (pk >= window[0]) & (pk < window[1]) & (pi >= window[2]) & (pi < window[3])
    out = {k: np.asarray(v)[..., keep] for k, v in a.items()
           if k.startswith("p_") and k != "p_hg"}
    out["p_pk"], out["p_pi"] = pk[keep].astype(a["p_pk"].dtype), pi[keep].astype(a["p_pi"].dtype)
    return out


def in_seq_order(parts):
    """Particle arrays (p_*) of several pieces as one, in the run's order (p_seq)."""
    keys = parts[0].keys()
    whole = {k: np.concatenate([p[k] for p in parts], axis=-1) for k in keys}
    perm = np.argsort(whole["p_seq"], kind="stable")
    return {k: v[..., perm] for k, v in whole.items()}


def _overlap(glob, loc, origin, shape):
    """Where the part of a piece at `glob` (the whole grid's indices; `loc` in the piece's own)
    falls in a window of `shape` at `origin` of the whole grid's arrays: (the window's slices,
    the piece's), or (None, None) where it falls outside."""
    dst, src = [], []
    for g, l, o, n in zip(glob, loc, origin, shape):
        lo, hi = max(g.start, o), min(g.stop, o + n)
        if lo >= hi:
            return None, None
        dst.append(slice(lo - o, hi - o))
        src.append(slice(l.start + lo - g.start, l.start + hi - g.start))
    return tuple(dst), tuple(src)


class WholeRun:
    """The whole run on rank 0 for the outputs and the summary: the solver's every attribute,
    with the gathered state (and the books it holds)."""

    def __init__(self, solver, state, part=None):
        self._solver = solver
        self.state = state
        self.part = part  # the run's particles (parallel.particles.gathered)

    def __getattr__(self, name):
        return getattr(self._solver, name)

    ie_out = property(lambda self: self.state.books.ie_out)
    mass_out_m = property(lambda self: self.state.books.mass_out_m)
    ke_floor_added = property(lambda self: self.state.books.ke_floor_added)
    n_max = property(lambda self: self.state.books.n_max)
