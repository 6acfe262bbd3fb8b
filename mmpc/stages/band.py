"""Band coverage (§6 of the paper): particles only in each material's interface band; the band
itself, and what a particle leaving it leaves in its cell."""
from __future__ import annotations

import numpy as np

from .. import _particles
from ..parallel import particles as pparticles
from ..parallel.exchange import exchange
from ..particles import ParticleStore
from ..seeding import FULL, lattice, seed_cells


def update(solver, dt=None, first=False):
    """The band recomputed after the sweeps. Particles of cells that left the band are removed
    (their cell already holds their state, §8); cells that entered it get particles from the
    cell state. State.pband: bit m set where material m lives on particles (over MPI its
    ghost layers are the neighbours' cells', exchanged; the particles made numbered as one
    process numbers them, parallel.particles.number_seeded)."""
    s, P, spec = solver.state, solver.part, solver.scene.particles
    bits = np.zeros(s.rho.shape, np.int32)
    masks = {}
    for m in solver.setup.pmats:
        masks[m] = band(s, m)
        bits |= np.where(masks[m], 1 << m, 0).astype(np.int32)
    n = P.n
    pk, pi, mat = P.pk[:n], P.pi[:n], P.mat[:n]
    keep = (bits[pk, pi] >> mat) & 1 == 1
    if not keep.all():
        if P.nh:
            store_back(P, ~keep, solver.setup.hist_max)
        P.keep(keep)
    lat = spec.lattice or lattice(spec.ppc)
    n0, first_id, keys = P.n, P.next_id, []
    for place, m in enumerate(solver.setup.pmats):
        n = P.n
        has = np.zeros(s.rho.shape, bool)
        sel = P.mat[:n] == m
        has[P.pk[:n][sel], P.pi[:n][sel]] = True
        need = masks[m] & (s.vf[m] > 0) & ~has
        keys.append(seed_cells(s, P, m, np.nonzero(need), lat, solver.scene.grid, place))
    pparticles.number_seeded(solver, np.concatenate(keys), n0, first_id)
    s.pband[...] = bits
    d = solver.domain
    for axis in ("x", "y"):  # (one process: nothing)
        exchange(d.cart, d.neighbours, [s.pband], solver.setup.cells, axis, False, s.geom.G)


def store_back(store: ParticleStore, removed, hmax):
    """Band removal (§6) with history: the grid copy of each cell the removed particles leave
    takes their values, by max or mass-weighted (mmpc.history), so a history survives leaving
    the band."""
    idx = np.nonzero(removed)[0]
    if len(idx) == 0:
        return
    m, k, i = store.mat[idx], store.pk[idx], store.pi[idx]
    mass = store.rho[idx] * store.vol[idx]
    for v in range(store.nh):
        hv = store.h[v, idx]
        if hmax[v]:
            store.hg[v][m, k, i] = _particles.NO_VALUE
            np.maximum.at(store.hg[v], (m, k, i), hv)
        else:
            H = np.zeros(store.hg[v].shape)
            M = np.zeros(store.hg[v].shape)
            np.add.at(H, (m, k, i), mass * hv)
            np.add.at(M, (m, k, i), mass)
            sel = M > 0
            store.hg[v][sel] = H[sel] / M[sel]


def neighbourhood(mask):
    """3 x 3 dilation of a boolean cell mask (edges: the cells that exist)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    o2 = out.copy()
    o2[:, 1:] |= out[:, :-1]
    o2[:, :-1] |= out[:, 1:]
    return o2


def band(state, m):
    """Cells in the interface band of material m (§6): their 3 x 3 neighbourhood holds m and some
    other material, each more than FULL of a cell (a round-off trace, 1e-15 of light inside a
    body, is no interface: counting it spread the band over the whole body). Interior cells
    only."""
    vf = state.vf
    present = vf[m] > FULL
    other = np.zeros_like(present)
    for j in range(vf.shape[0]):
        if j != m:
            other |= vf[j] > FULL
    b = neighbourhood(present) & neighbourhood(other)
    g = state.geom
    inner = np.zeros_like(b)
    inner[g.interior] = True
    return b & inner
