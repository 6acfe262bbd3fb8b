"""The halo exchange: the ghost layers of a block that are its neighbours' cells, nodes or faces,
copied from them through the Cartesian communicator. Every field of one halo stage goes in one
contiguous NumPy buffer per neighbour along an axis (nothing pickled), and both neighbours'
messages are in flight at once (Isend / Irecv, one wait): one synchronisation of the
neighbours an axis, whatever the stage carries. The x direction first over the block's rows,
then y over the whole width, ghosts included, so that the corner ghosts are the diagonal
neighbour's (as the physical fill, x sides then y sides, makes them on one process)."""
from __future__ import annotations

import numpy as np

# message tags: (direction, towards the high side)
TAGS = {("x", True): 11, ("x", False): 12, ("y", True): 13, ("y", False): 14}


def exchange(cart, neighbours, arrays, rng, axis: str, nodes: bool, G: int):
    """Copy into the ghost layers of every array (2D, [k, i]) along `axis` the neighbours'
    layers. rng = (k0, k1, i0, i1): the block's cells or nodes (Setup.cells, Setup.nodes);
    nodes: node arrays, whose edge nodes both blocks hold (the layers sent are the G beyond
    it). neighbours = (left, right, bottom, top): a rank, or None for the domain's side; G: the
    ghost layers (mmpc.geometry.ghosts)."""
    exchange_parts(cart, neighbours, [(arrays, rng, nodes)], axis, G)


def _layers(arrays, rng, axis, nodes, G, which):
    """Per array the views of its layers along `axis` (exchange's rng and nodes) named in
    which: 0 sent up, 1 sent down, 2 received from below, 3 received from above."""
    k0, k1, i0, i1 = rng
    e = 1 if nodes else 0
    a0, a1 = (i0, i1) if axis == "x" else (k0, k1)
    starts = (a1 - e - G, a0 + e, a0 - G, a1)
    if axis == "x":
        return [[a[k0:k1, starts[j]:starts[j] + G] for j in which] for a in arrays]
    return [[a[starts[j]:starts[j] + G] for j in which] for a in arrays]


def exchange_parts(cart, neighbours, parts, axis: str, G: int):
    """exchange() of several groups at once, parts: (arrays, rng, nodes) each (cells, nodes,
    face arrays with their own ranges), all in one message to each neighbour along `axis`."""
    if cart is None:
        return
    lo_n, hi_n = (neighbours[0], neighbours[1]) if axis == "x" else (neighbours[2], neighbours[3])
    if lo_n is None and hi_n is None:
        return
    # (sent, received): towards the high neighbour what it receives from below, and back
    ways = ([(hi_n, True, 0, 3)] if hi_n is not None else []) + \
           ([(lo_n, False, 1, 2)] if lo_n is not None else [])
    which = [j for _, _, s, r in ways for j in (s, r)]
    views = [v for arrays, rng, nodes in parts if arrays
             for v in _layers(arrays, rng, axis, nodes, G, which)]
    if not views:
        return
    sends, recvs = [], []
    for w in range(len(ways)):
        sent = [v[2 * w] for v in views]
        buf, at = np.empty(sum(v.size for v in sent)), 0
        for v in sent:
            buf[at:at + v.size].reshape(v.shape)[...] = v
            at += v.size
        sends.append(buf)
        recvs.append(np.empty(sum(v[2 * w + 1].size for v in views)))
    swap(cart, [(nb, b, TAGS[(axis, up)], r, TAGS[(axis, not up)])
                for (nb, up, _, _), b, r in zip(ways, sends, recvs)])
    for w, buf in enumerate(recvs):
        at = 0
        for v in views:
            v = v[2 * w + 1]
            v[...] = buf[at:at + v.size].reshape(v.shape)
            at += v.size


def swap(cart, pairs):
    """The messages with a block's neighbours along an axis, all in flight at once: pairs of
    (neighbour, buffer sent, its tag, buffer received into, its tag); with one neighbour one
    Sendrecv both ways."""
    if len(pairs) == 1:
        (nb, sent, stag, into, rtag), = pairs
        cart.Sendrecv(sent, nb, stag, into, nb, rtag)
        return
    from mpi4py import MPI
    reqs = [cart.Irecv(into, nb, rtag) for nb, _, _, into, rtag in pairs]
    reqs += [cart.Isend(sent, nb, stag) for nb, sent, stag, _, _ in pairs]
    MPI.Request.Waitall(reqs)
