"""The halo exchange: the ghost layers of a block that are its neighbours' cells or nodes,
copied from them through the Cartesian communicator. The fields of one halo stage go in one
contiguous NumPy buffer per direction (Sendrecv with buffer objects: nothing pickled). The x
direction first over the block's rows, then y over the whole width, ghosts included, so that
the corner ghosts are the diagonal neighbour's (as the physical fill, x sides then y sides,
makes them on one process)."""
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
    if cart is None or not arrays:
        return
    from mpi4py import MPI
    k0, k1, i0, i1 = rng
    e = 1 if nodes else 0
    if axis == "x":
        lo_n, hi_n = neighbours[0], neighbours[1]
        a0, a1 = i0, i1
        part = lambda a, s: a[k0:k1, s]
        shape = (len(arrays), k1 - k0, G)
    else:
        lo_n, hi_n = neighbours[2], neighbours[3]
        a0, a1 = k0, k1
        part = lambda a, s: a[s, :]
        shape = (len(arrays), G, arrays[0].shape[1])
    if lo_n is None and hi_n is None:
        return
    # my layers next to my high edge: the high neighbour's low ghosts
    send_hi = slice(a1 - e - G, a1 - e)
    send_lo = slice(a0 + e, a0 + e + G)
    recv_lo, recv_hi = slice(a0 - G, a0), slice(a1, a1 + G)
    null = MPI.PROC_NULL
    for towards_hi in (True, False):
        dest = hi_n if towards_hi else lo_n
        src = lo_n if towards_hi else hi_n
        sbuf = np.empty(shape)
        if dest is not None:
            s = send_hi if towards_hi else send_lo
            for j, a in enumerate(arrays):
                sbuf[j] = part(a, s)
        rbuf = np.empty(shape)
        tag = TAGS[(axis, towards_hi)]
        cart.Sendrecv(sbuf, dest if dest is not None else null, tag,
                      rbuf, src if src is not None else null, tag)
        if src is not None:
            r = recv_lo if towards_hi else recv_hi
            for j, a in enumerate(arrays):
                part(a, r)[...] = rbuf[j]
