"""Particles over MPI (docs/decisions.md, "Particles over MPI"): a rank holds the particles of
its block's cells, in the run's order (the store's order on one process: seq, the id each
particle was made with). Before a sweep a rank receives copies of the particles in its
neighbours' cells next to its edges along the sweep, so that a face on a block edge is decided
from the same donor on both sides; after it a rank keeps what is in its own cells (a particle
the sweep carried over an edge is the neighbour's, which made the same move), numbers the
particles it made as one process numbers them, and puts its store in the run's order again.
Particles leave a cell only in a sweep, so nothing else migrates. One process: nothing is sent
and the numbers are the kernel's.

Messages are NumPy buffers (Isend / Irecv, Allgatherv): every field of the record, the strain and
the history as float64 columns (the integers are below 2^53, exact)."""
from __future__ import annotations

import numpy as np

from .. import _particles
from ..particles import FIELDS, SCRATCH

TAG = {("x", True): 31, ("x", False): 32, ("y", True): 33, ("y", False): 34}
COLUMNS = (*FIELDS, *SCRATCH)


def _pack(P, sel):
    """The particles at indices sel as a (columns, count) float64 buffer."""
    out = np.empty((len(COLUMNS) + P.nh, len(sel)))
    for j, name in enumerate(COLUMNS):
        out[j] = getattr(P, name)[sel]
    if P.nh:
        out[len(COLUMNS):] = P.h[:, sel]
    return out


def _append(P, buf):
    """Append the particles of a _pack buffer to the store (ids and order as given)."""
    m = buf.shape[1]
    if m == 0:
        return
    P.ensure(m)
    sl = slice(P.n, P.n + m)
    for j, name in enumerate(COLUMNS):
        a = getattr(P, name)
        a[sl] = buf[j].astype(a.dtype) if a.dtype.kind != "f" else buf[j]
    if P.nh:
        P.h[:, sl] = buf[len(COLUMNS):]
    P.n += m


def ghost_copies(solver, axis: str):
    """Before the sweep along `axis`: copies of the neighbours' particles in their cells next
    to this block's edges along it, put in this block's ghost cells there (their cell indices
    made this block's), and the neighbours' cells of the history's grid copy in its ghost
    layers along it (the sweep advects it where a particle material is in grid form).
    Collective between neighbours; nothing on one process."""
    d = solver.domain
    if d.cart is None:
        return
    from .exchange import exchange, swap
    P, g = solver.part, solver.state.geom
    G, n = g.G, P.n
    if P.nh:  # (along x every row, the ghost rows too: a sweep walks one ghost line each side;
        # along y the rows next to the edges, over the whole width)
        k0, k1, i0, i1 = solver.setup.cells
        exchange(d.cart, d.neighbours, [P.hg[v, m] for v in range(P.nh)
                                        for m in range(P.hg.shape[1])],
                 (0, P.hg.shape[2], i0, i1) if axis == "x" else (k0, k1, i0, i1), axis,
                 False, G)
    if axis == "x":
        lo_n, hi_n, along, N = d.neighbours[0], d.neighbours[1], P.pi, g.nx
    else:
        lo_n, hi_n, along, N = d.neighbours[2], d.neighbours[3], P.pk, g.ny
    if lo_n is None and hi_n is None:
        return
    # both neighbours at once: the counts, then the buffers (one synchronisation each).
    # Per neighbour: its rank, my cells next to it, the ghost cells its copies go in, whether
    # it is above
    nbs = [(nb, G + N - 1 if up else G, G + N if up else G - 1, up)
           for nb, up in ((hi_n, True), (lo_n, False)) if nb is not None]
    bufs = [_pack(P, np.nonzero(along[:n] == edge)[0]) for _, edge, _, _ in nbs]
    counts = [np.zeros(1, np.int64) for _ in nbs]
    swap(d.cart, [(nb, np.array([b.shape[1]], np.int64), TAG[(axis, up)], c,
                   TAG[(axis, not up)]) for (nb, _, _, up), b, c in zip(nbs, bufs, counts)])
    got = [np.empty((b.shape[0], int(c[0]))) for b, c in zip(bufs, counts)]
    swap(d.cart, [(nb, b, TAG[(axis, up)] + 10, r, TAG[(axis, not up)] + 10)
                  for (nb, _, _, up), b, r in zip(nbs, bufs, got)])
    j = COLUMNS.index("pi" if axis == "x" else "pk")
    for rbuf, (_, _, ghost, _) in zip(got, nbs):  # the sender's edge cell: my ghost cell
        rbuf[j] = ghost
    got = [rbuf for rbuf in got if rbuf.shape[1]]
    if got:  # (the store is in the run's order here: each stage leaves it so)
        # both neighbours' copies, in the run's order among themselves, then among this
        # block's own: a cell's sums over the particles a sweep carries into it run in it
        got = np.concatenate(got, axis=1)
        _append(P, got[:, np.argsort(got[COLUMNS.index("seq")], kind="stable")])
        in_order(P)


def number_made(solver, axis: str, n_old: int, next_id: int):
    """After the sweep along `axis`, before the particles outside this block go: the particles
    this rank made (the kernel's [n_old, n), in its lines' order) numbered as one
    process numbers them: line by line over the whole grid, along a line in face order, so
    after those the blocks before this one along the line made. Counted are those made in the
    block's lines, in its cells or in the ghost cells of the domain's sides (one process
    numbers those too before they go); the others, in the neighbours' cells, are theirs.
    Returns the run's next free id. Collective; one process: the kernel's numbers stand."""
    d, P, g = solver.domain, solver.part, solver.state.geom
    n, G = P.n, g.G
    new = np.arange(n_old, n)
    if d.cart is None:
        return next_id + len(new)
    left, right, bottom, top = d.physical
    if axis == "x":
        line, along, nlines, N, lo_side, hi_side = P.pk[new], P.pi[new], g.ny, g.nx, left, right
    else:
        line, along, nlines, N, lo_side, hi_side = P.pi[new], P.pk[new], g.nx, g.ny, bottom, top
    line = line.astype(np.int64) - G
    ours = ((line >= 0) & (line < nlines)
            & ((along >= G) | lo_side) & ((along < G + N) | hi_side))
    new, line = new[ours], line[ours]
    mine = np.bincount(line, minlength=nlines).astype(np.int64)
    # every rank's counts for the lines of its block, in rank order
    sizes = np.array([(b[2] if axis == "x" else b[3]) for b in
                      (d.blocks.block(r) for r in range(d.size))], np.int64)
    every = np.empty(int(sizes.sum()), np.int64)
    d.cart.Allgatherv(mine, [every, sizes])
    per_line = np.zeros(d.scene.grid.ny if axis == "x" else d.scene.grid.nx, np.int64)
    before = np.zeros(nlines, np.int64)  # in my lines, made by the blocks before mine
    my0, my_along = (g.origin[0], g.origin[1]) if axis == "x" else (g.origin[1], g.origin[0])
    off = 0
    for r in range(d.size):
        k0, i0, ny, nx = d.blocks.block(r)
        l0, m, a0 = (k0, ny, i0) if axis == "x" else (i0, nx, k0)
        c = every[off:off + m]
        off += m
        per_line[l0:l0 + m] += c
        if l0 == my0 and a0 < my_along:
            before += c
    start = (next_id + np.concatenate([[0], np.cumsum(per_line)[:-1]])[my0:my0 + nlines]
             + before)
    # the kernel makes them in line order: each one's place in its line's run
    first = np.concatenate([[0], np.cumsum(mine)[:-1]])
    ids = start[line] + (np.arange(len(new)) - first[line])
    P.pid[new] = ids
    P.seq[new] = ids
    return next_id + int(per_line.sum())


def in_order(P):
    """Put the store in the run's order (seq, every particle's own), where it is not: two runs
    in order (the store and the particles added after it) are merged in place
    (_particles.merge_runs; of equal seqs the earlier first, as the sort), anything else is
    sorted."""
    n = P.n
    seq = P.seq[:n]
    if n < 2:
        return
    down = np.flatnonzero(seq[1:] < seq[:-1])
    if len(down) == 0:
        return
    if len(down) == 1:
        L = int(down[0]) + 1
        pos = np.searchsorted(seq[:L], seq[L:], side="right").astype(np.intp)
        _particles.merge_runs(P.kernel_arrays(), L, n, pos)
        return
    perm = np.argsort(seq, kind="stable")
    for name in COLUMNS:
        a = getattr(P, name)
        a[:n] = a[:n][perm]
    if P.nh:
        P.h[:, :n] = P.h[:, :n][:, perm]


def number_seeded(solver, keys, n0=0, first_id=0):
    """The ids of the particles [n0, n) a seeding made (the start's, or the band's new cells':
    mmpc.seeding), as one process gives them: from first_id (the run's next id before it) on,
    each one's place in the order of the seeding's keys over the whole grid (equal keys are
    one cell's, in the order made); the run's next id after them. Gathers one key a particle
    on every rank. One process: the ids given stand."""
    d, P = solver.domain, solver.part
    if d.cart is None:
        return
    keys = np.ascontiguousarray(keys, np.int64)
    sizes = np.array(d.cart.allgather(len(keys)), np.int64)
    every = np.empty(int(sizes.sum()), np.int64)
    d.cart.Allgatherv(keys, [every, sizes])
    every.sort(kind="stable")
    lo = np.searchsorted(every, keys, "left")
    # among equal keys (one cell's, all on this rank, contiguous): their order made
    first = np.searchsorted(keys, keys, "left")
    ids = first_id + lo + (np.arange(len(keys)) - first)
    P.pid[n0:n0 + len(keys)] = ids
    P.seq[n0:n0 + len(keys)] = ids
    P.next_id = first_id + int(sizes.sum())


def total(solver) -> int:
    """The run's particle count (every rank's summed). Collective."""
    d = solver.domain
    if d.cart is None:
        return solver.part.n
    from mpi4py import MPI
    return int(d.cart.allreduce(int(solver.part.n), op=MPI.SUM))


def gathered(solver):
    """The run's particles on rank 0 as one store (their cells in the whole grid's indices, in
    the run's order, the history's grid copy put together), None on the other ranks; the
    store itself on one process. Each rank sends its particles in one buffer. Collective (the
    Result from Python at the end, a monitor that reads them, an on_output callback)."""
    d, P, g = solver.domain, solver.part, solver.state.geom
    if d.cart is None:
        return P
    k0, i0 = g.origin
    buf = _pack(P, np.arange(P.n))
    buf[COLUMNS.index("pk")] += k0
    buf[COLUMNS.index("pi")] += i0
    sizes = d.cart.gather(buf.shape[1], root=0)
    hg = np.ascontiguousarray(P.hg)
    if not d.root:
        d.cart.Send(buf, dest=0, tag=51)
        if P.nh:
            d.cart.Send(hg, dest=0, tag=52)
        return None
    from ..geometry import ghosts
    from ..particles import ParticleStore
    from .domain import given
    G = ghosts(d.scene)
    NY, NX = d.scene.grid.ny + 2 * G, d.scene.grid.nx + 2 * G
    bufs, whole_hg = [buf], np.zeros(P.hg.shape[:2] + (NY, NX))
    for r in range(1, d.size):
        b = np.empty((buf.shape[0], sizes[r]))
        d.cart.Recv(b, source=r, tag=51)
        bufs.append(b)
    for r in range(d.size):
        if not P.nh:
            break
        loc, glob = given(d.blocks, r, True, G)
        if r == 0:
            h = hg
        else:
            k0r, i0r, nyr, nxr = d.blocks.block(r)
            h = np.empty(P.hg.shape[:2] + (nyr + 2 * G, nxr + 2 * G))
            d.cart.Recv(h, source=r, tag=52)
        whole_hg[(Ellipsis,) + glob] = h[(Ellipsis,) + loc]
    allb = np.concatenate(bufs, axis=1)
    allb = allb[:, np.argsort(allb[COLUMNS.index("seq")], kind="stable")]
    out = ParticleStore(history=P.history, grid_shape=whole_hg.shape[1:])
    _append(out, allb)
    out.next_id = P.next_id
    if P.nh:
        out.hg[...] = whole_hg
    return out


def local(d, P):
    """This block's part of a whole grid's particle store (a one-process checkpoint restarted
    on N ranks): the particles in its cells, their cells in its indices, the history's grid
    copy cut as Domain.local cuts the state; the store itself on one process."""
    if d.whole:
        return P
    from ..geometry import ghosts
    from ..particles import ParticleStore
    G = ghosts(d.scene)
    k0, i0, ny, nx = d.block
    n = P.n
    K, I = P.pk[:n] - G, P.pi[:n] - G
    sel = np.nonzero((K >= k0) & (K < k0 + ny) & (I >= i0) & (I < i0 + nx))[0]
    buf = _pack(P, sel)
    buf[COLUMNS.index("pk")] -= k0
    buf[COLUMNS.index("pi")] -= i0
    out = ParticleStore(history=P.history,
                        grid_shape=(P.hg.shape[1], ny + 2 * G, nx + 2 * G))
    _append(out, buf)
    out.next_id = P.next_id
    if P.nh:
        out.hg[...] = P.hg[..., k0:k0 + ny + 2 * G, i0:i0 + nx + 2 * G]
    return out
