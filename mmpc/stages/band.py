"""Band coverage (§6 of the paper): particles only in each material's interface band."""
from __future__ import annotations

import numpy as np

from ..particles import band, lattice, seed_cells, store_back


def update(h, dt=None, first=False):
    """The band recomputed after the sweeps. Particles of cells that left the band are removed
    (their cell already holds their state, §8); cells that entered it get particles from the
    cell state. State.pband: bit m set where material m lives on particles."""
    s, P, po = h.state, h.part, h.scene.particles
    bits = np.zeros(s.rho.shape, np.int32)
    masks = {}
    for m in h.setup.pmats:
        masks[m] = band(s, m)
        bits |= np.where(masks[m], 1 << m, 0).astype(np.int32)
    n = P.n
    pk, pi, mat = P.pk[:n], P.pi[:n], P.mat[:n]
    keep = (bits[pk, pi] >> mat) & 1 == 1
    if not keep.all():
        if P.nh:
            store_back(P, ~keep, h.setup.hist_max)
        P.keep(keep)
    lat = po.lattice or lattice(po.ppc)
    for m in h.setup.pmats:
        n = P.n
        has = np.zeros(s.rho.shape, bool)
        sel = P.mat[:n] == m
        has[P.pk[:n][sel], P.pi[:n][sel]] = True
        need = masks[m] & (s.vf[m] > 0) & ~has
        seed_cells(s, P, m, np.nonzero(need), lat)
    s.pband[...] = bits
