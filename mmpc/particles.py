"""The particle store (struct of arrays that grows and compacts without Python loops) and the
initial seeding (METHOD.md §2.2, issue 4)."""
from __future__ import annotations

import math

import numpy as np

from .state import G

FIELDS = {"x": np.float64, "y": np.float64, "pk": np.int32, "pi": np.int32, "mat": np.int32,
          "vol": np.float64, "rho": np.float64, "e": np.float64, "pid": np.int64,
          "lin": np.int64}


class ParticleStore:
    """Particles 0..n-1 live in the first n slots of every array; capacity grows by doubling.
    History variables (mmpc.history) are the rows of h (nh x capacity); hg is their grid copy
    per material and cell (nh x nmat x rows x columns), used where a material is in grid form."""

    def __init__(self, cap=1024, history=(), grid_shape=None):
        self.n = 0
        self.next_id = 0
        self.cap = cap
        from .history import names
        self.history = names(history)  # the variables' names (their combine rules: Hydro)
        for name, dt in FIELDS.items():
            setattr(self, name, np.zeros(cap, dt))
        self.h = np.zeros((len(self.history), cap))
        self.hg = np.zeros((len(self.history),) + tuple(grid_shape or (0, 0, 0)))

    @property
    def nh(self):
        return len(self.history)

    def ensure(self, extra: int):
        """Room for `extra` more particles (the splits of one sweep)."""
        need = self.n + extra
        if need <= self.cap:
            return
        cap = max(need, 2 * self.cap)
        for name in FIELDS:
            a = getattr(self, name)
            b = np.zeros(cap, a.dtype)
            b[:self.n] = a[:self.n]
            setattr(self, name, b)
        h = np.zeros((self.nh, cap))
        h[:, :self.n] = self.h[:, :self.n]
        self.h = h
        self.cap = cap

    def keep(self, mask):
        """Keep the particles where mask (length n) is true, in order."""
        k = int(mask.sum())
        for name in FIELDS:
            a = getattr(self, name)
            a[:k] = a[:self.n][mask]
        if self.nh:
            self.h[:, :k] = self.h[:, :self.n][:, mask]
        self.n = k

    def add(self, h=None, **cols):
        """Append particles (columns of FIELDS but pid, lin); h: their history (nh x count)."""
        m = len(cols["x"])
        self.ensure(m)
        for name in FIELDS:
            if name in ("pid", "lin"):
                continue
            getattr(self, name)[self.n:self.n + m] = cols[name]
        if self.nh:
            self.h[:, self.n:self.n + m] = 0.0 if h is None else h
        self.pid[self.n:self.n + m] = np.arange(self.next_id, self.next_id + m)
        self.lin[self.n:self.n + m] = -1
        self.next_id += m
        self.n += m

    def mass(self, mat=None):
        sl = slice(0, self.n)
        m = self.rho[sl] * self.vol[sl]
        return float(m.sum() if mat is None else m[self.mat[sl] == mat].sum())

    def arrays(self):
        out = {f"p_{name}": getattr(self, name)[:self.n].copy() for name in FIELDS}
        if self.nh:
            out["p_h"] = self.h[:, :self.n].copy()
            out["p_hg"] = self.hg.copy()
        return out

    def load(self, arrays, next_id):
        n = len(arrays["p_x"])
        self.n = 0
        self.ensure(n)
        for name in FIELDS:
            getattr(self, name)[:n] = arrays[f"p_{name}"]
        if self.nh:
            self.h[:, :n] = arrays["p_h"]
            self.hg[...] = arrays["p_hg"]
        self.n = n
        self.next_id = next_id


def lattice(ppc: int):
    """Sub-cell lattice (nx_sub, ny_sub) of ppc points: s x s for a perfect square, else ppc x 1."""
    s = math.isqrt(ppc)
    return (s, s) if s * s == ppc else (ppc, 1)


def material_at(scene, X, Y):
    """Index of the material painted last at each point (the regions' order)."""
    out = np.full(np.broadcast(X, Y).shape, -1)
    for r in scene.regions:
        out[r.shape.contains(X, Y)] = scene.material_index(r.material)
    return out


def seed(scene, state, store: ParticleStore, materials, ppc: int, lat=None):
    """ppc particles per cell on a regular sub-lattice for each material in `materials`, each
    with an equal share of the material's volume in the cell; lattice points outside the
    material's painted region are dropped (a cell keeps at least one particle, at its centre)."""
    g = state.geom
    nsx, nsy = lat or lattice(ppc)
    K, I = np.meshgrid(np.arange(G, G + g.ny), np.arange(G, G + g.nx), indexing="ij")
    x0 = g.xn[I]
    y0 = g.yn[K]
    dx = g.dxc[I]
    dy = g.dyc[K]
    for m in materials:
        vf = state.vf[m][G:G + g.ny, G:G + g.nx]
        cells = vf > 0
        pts = []
        for a in range(nsx):
            for b in range(nsy):
                X = x0 + (a + 0.5) / nsx * dx
                Y = y0 + (b + 0.5) / nsy * dy
                pts.append((X, Y, material_at(scene, X, Y) == m))
        inside = np.array([p[2] for p in pts]) & cells[None]
        count = inside.sum(axis=0)
        lone = cells & (count == 0)  # a sliver of the material: one particle at the centre
        vm = vf * g.vol[G:G + g.ny, G:G + g.nx]
        share = np.where(count > 0, vm / np.maximum(count, 1), vm)
        cols = {k: [] for k in ("x", "y", "pk", "pi", "mat", "vol", "rho", "e")}
        rho_m = state.rho_m[m][G:G + g.ny, G:G + g.nx]
        e_m = state.e_m[m][G:G + g.ny, G:G + g.nx]

        def put(sel, X, Y, V):
            cols["x"].append(X[sel]); cols["y"].append(Y[sel])
            cols["pk"].append(K[sel]); cols["pi"].append(I[sel])
            cols["mat"].append(np.full(int(sel.sum()), m))
            cols["vol"].append(V[sel]); cols["rho"].append(rho_m[sel]); cols["e"].append(e_m[sel])

        for j, (X, Y, _) in enumerate(pts):
            put(inside[j], X, Y, share)
        put(lone, x0 + 0.5 * dx, y0 + 0.5 * dy, vm)
        store.add(**{k: np.concatenate(v) for k, v in cols.items()})


def seed_cells(state, store: ParticleStore, m: int, cells, lat):
    """Particles of material m in the given cells ((k, i) index arrays, ghost-layer indices):
    a sub-lattice of lat = (nx_sub, ny_sub) points, each with an equal share of the cell's
    volume of m and the cell's state (creation when a cell enters the band, §6)."""
    k, i = cells
    if len(k) == 0:
        return
    g = state.geom
    nsx, nsy = lat
    vm = state.vf[m][k, i] * g.vol[k, i] / (nsx * nsy)
    cols = {c: [] for c in ("x", "y", "pk", "pi", "mat", "vol", "rho", "e")}
    for a in range(nsx):
        for b in range(nsy):
            cols["x"].append(g.xn[i] + (a + 0.5) / nsx * g.dxc[i])
            cols["y"].append(g.yn[k] + (b + 0.5) / nsy * g.dyc[k])
            cols["pk"].append(k); cols["pi"].append(i)
            cols["mat"].append(np.full(len(k), m)); cols["vol"].append(vm)
            cols["rho"].append(state.rho_m[m][k, i]); cols["e"].append(state.e_m[m][k, i])
    h = np.tile(store.hg[:, m, k, i], (1, nsx * nsy)) if store.nh else None
    store.add(h=h, **{c: np.concatenate(v) for c, v in cols.items()})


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
            store.hg[v][m, k, i] = -1e300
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
    other material. Interior cells only."""
    vf = state.vf
    present = vf[m] > 0
    other = np.zeros_like(present)
    for j in range(vf.shape[0]):
        if j != m:
            other |= vf[j] > 0
    b = neighbourhood(present) & neighbourhood(other)
    g = state.geom
    inner = np.zeros_like(b)
    inner[g.interior] = True
    return b & inner
