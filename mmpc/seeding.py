"""Seeding particles: the initial seeding of the particle materials (the paper's §2.2;
docs/method.md, "Seeding") and the cells that enter the band (§6)."""
from __future__ import annotations

import math

import numpy as np

from .paint import cell_fractions, rect_pieces
from .particles import ParticleStore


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


FULL = 1e-9  # a cell whose fraction of a material is within this of 1 is full of it
SAMPLES = 8  # points along x per band of a partly filled cell (the staircase's resolution)


def _volumes(state, y, w, area, cell):
    """Each box's share of its cell's volume of the material (the box's area, times its
    radius in r-z, over the sum of those in its cell); cell: the box's cell number."""
    g = state.geom
    wt = area * (np.abs(y) if not g.planar else 1.0)
    tot = np.bincount(cell, weights=wt, minlength=cell.max() + 1 if len(cell) else 0)
    return w * wt / np.where(tot[cell] > 0, tot[cell], 1.0)


def _lattice_boxes(state, k, i, lat):
    """The lattice boxes of cells (k, i): centres, widths, cell numbers (index into k), each
    box's place on the lattice."""
    g = state.geom
    nsx, nsy = lat
    X, Y, WX, WY, C, S = [], [], [], [], [], []
    for a in range(nsx):
        for b in range(nsy):
            S.append(np.full(len(k), a * nsy + b))
            X.append(g.xn[i] + (a + 0.5) / nsx * g.dxc[i])
            Y.append(g.yn[k] + (b + 0.5) / nsy * g.dyc[k])
            WX.append(g.dxc[i] / nsx)
            WY.append(g.dyc[k] / nsy)
            C.append(np.arange(len(k)))
    return [np.concatenate(v) for v in (X, Y, WX, WY, C, S)]


def _staircase_boxes(scene, state, m, k, i, rows, q=SAMPLES):
    """Boxes of material m in partly filled cells (k, i): each cell cut into `rows` bands, each
    band sampled at q points along x; a run of points where m is painted last is a box (the
    band's height, the run's length). A cell where no point holds m gets one box at its
    centre with the cell's shape scaled to the fraction. The boxes come band by band (their
    band in S; the lone boxes last, S = rows)."""
    g = state.geom
    X, Y, WX, WY, C, S = [], [], [], [], [], []
    dx, dy = g.dxc[i], g.dyc[k]
    for b in range(rows):
        yb = g.yn[k] + (b + 0.5) / rows * dy
        xs = g.xn[i][:, None] + (np.arange(q)[None, :] + 0.5) / q * dx[:, None]
        cov = material_at(scene, xs, np.broadcast_to(yb[:, None], xs.shape)) == m
        pad = np.zeros((len(k), q + 2), np.int8)
        pad[:, 1:-1] = cov
        d = np.diff(pad, axis=1)
        c0, s0 = np.nonzero(d == 1)
        c1, s1 = np.nonzero(d == -1)
        x0 = g.xn[i[c0]] + s0 / q * dx[c0]
        x1 = g.xn[i[c1]] + s1 / q * dx[c1]
        X.append(0.5 * (x0 + x1)); WX.append(x1 - x0)
        Y.append(yb[c0]); WY.append(dy[c0] / rows); C.append(c0); S.append(np.full(len(c0), b))
    X, Y, WX, WY, C, S = [np.concatenate(v) for v in (X, Y, WX, WY, C, S)]
    lone = np.ones(len(k), bool)
    lone[C] = False
    if lone.any():
        c = np.nonzero(lone)[0]
        f = np.sqrt(state.vf[m][k[c], i[c]])
        X = np.concatenate([X, g.xc[i[c]]]); Y = np.concatenate([Y, g.yc[k[c]]])
        WX = np.concatenate([WX, f * dx[c]]); WY = np.concatenate([WY, f * dy[c]])
        C = np.concatenate([C, c])
        S = np.concatenate([S, np.full(len(c), rows)])
    return X, Y, WX, WY, C, S


def _runs(mask):
    """The runs of True in each row of mask: per row a tuple of (start, end) column pairs."""
    pad = np.zeros((mask.shape[0], mask.shape[1] + 2), np.int8)
    pad[:, 1:-1] = mask
    d = np.diff(pad, axis=1)
    return [tuple(zip(np.nonzero(r == 1)[0], np.nonzero(r == -1)[0])) for r in d]


def _piece_boxes(scene, state, m, k, i, fr):
    """Boxes of material m in partly filled cells (k, i) cut only by rectangles, exactly: the
    cell's pieces (paint.rect_pieces) where m is painted last, joined along each row of pieces
    into runs, and rows with the same runs stacked into one box. Returns the boxes of the
    cells it did and a mask of the cells it could not (a shape that is not a rectangle)."""
    g = state.geom
    mat = np.array([scene.material_index(r.material) for r in scene.regions] + [-1])
    X, Y, WX, WY, C = [], [], [], [], []
    rest = np.zeros(len(k), bool)
    for c, (kk, ii) in enumerate(zip(k - g.G, i - g.G)):
        pieces = rect_pieces(scene.regions, g, kk, ii, fr)
        if pieces is None:
            rest[c] = True
            continue
        xs, ys, last = pieces
        runs = _runs(mat[last] == m)
        r0 = 0
        for r in range(1, len(runs) + 1):
            if r < len(runs) and runs[r] == runs[r0]:
                continue
            for a, b in runs[r0]:
                X.append(0.5 * (xs[a] + xs[b])); WX.append(xs[b] - xs[a])
                Y.append(0.5 * (ys[r0] + ys[r])); WY.append(ys[r] - ys[r0])
                C.append(c)
            r0 = r
    S = np.zeros(len(C), int)
    return [np.array(v, dtype=int if v is C else float) for v in (X, Y, WX, WY, C)] + [S], rest


def order_keys(grid, g, place, kind, sub, k, i, boxes):
    """The keys of boxes (made for the cells (k, i) of geometry g, a block of the whole
    `grid`) in the order the seeding makes them: their material's place among the particle
    materials (the order they are seeded in), the cells' kind, the box's place in its cell
    (boxes[5], below sub), the cell's index in the whole grid's row-major order."""
    C, S = boxes[4], boxes[5]
    cell = (k[C] - g.G + g.origin[0]) * grid.nx + (i[C] - g.G + g.origin[1])
    return ((((place * 3 + kind) * sub + S) * (grid.nx * grid.ny)) + cell).astype(np.int64)


def _add_boxes(state, store, m, k, i, boxes, h=None):
    g = state.geom
    X, Y, WX, WY, C = boxes[:5]
    vm = state.vf[m][k, i] * g.vol[k, i]
    vol = _volumes(state, Y, vm[C], WX * WY, C)
    store.add(h=h if h is None else h[:, C], x=X, y=Y, wx=WX, wy=WY,
              pk=k[C], pi=i[C], mat=np.full(len(X), m), vol=vol,
              rho=state.rho_m[m][k[C], i[C]], e=state.e_m[m][k[C], i[C]])


def seed(scene, state, store: ParticleStore, materials, ppc: int, lat=None, rows=None):
    """Particles of each material in `materials` (docs/method.md, "Seeding"): a cell full of it
    gets ppc boxes on a regular sub-lattice (lat, default lattice(ppc)); a cell it fills in part
    gets the exact boxes of its pieces where only rectangles cut it (_piece_boxes), else the
    staircase of its painted shape (_staircase_boxes, `rows` bands, default 4 ppc).
    The boxes share the material's volume in the cell by their areas (times radius in r-z).
    Returns each particle's key in the seeding's order: its material's place in `materials`, its
    cell's kind (full, pieces, staircase), its place among its cell's boxes of that kind (on the
    lattice; the band), then its cell in the whole grid's row-major order (g.origin: the block's
    first cell). The particles are made in the order of their keys (equal keys are one cell's,
    in the order made), by one process and by each block alike, so that a run over MPI numbers
    them as one process does (mmpc/parallel/particles.py)."""
    g = state.geom
    lat = lat or lattice(ppc)
    rows = rows or 4 * ppc
    sub = max(lat[0] * lat[1], rows + 1)
    keys = [np.zeros(0, np.int64)]

    def add(m, kind, k, i, boxes):
        _add_boxes(state, store, m, k, i, boxes)
        keys.append(order_keys(scene.grid, g, place, kind, sub, k, i, boxes))
    fr = [np.broadcast_to(cell_fractions(r.shape, g, scene.numerics.subsample),
                          (g.ny, g.nx)) for r in scene.regions]
    for place, m in enumerate(materials):
        vf = state.vf[m][g.interior]
        k, i = np.nonzero(vf > 0)
        k, i = k + g.G, i + g.G
        full = state.vf[m][k, i] >= 1.0 - FULL
        if full.any():
            add(m, 0, k[full], i[full], _lattice_boxes(state, k[full], i[full], lat))
        k, i = k[~full], i[~full]
        if len(k):
            boxes, rest = _piece_boxes(scene, state, m, k, i, fr)
            add(m, 1, k, i, boxes)
            if rest.any():
                add(m, 2, k[rest], i[rest],
                    _staircase_boxes(scene, state, m, k[rest], i[rest], rows))
    return np.concatenate(keys)


def _side_boxes(state, m, k, i):
    """One box of material m in each part-filled cell (k, i), against the side its neighbours
    hold more of it (the larger of the two central differences of its fraction): the cell's
    extent across, the fraction's share along (by r dr along the radius of an r-z grid)."""
    g = state.geom
    vf = state.vf[m]
    f = vf[k, i]
    gx = vf[k, i + 1] - vf[k, i - 1]
    gy = vf[k + 1, i] - vf[k - 1, i]
    xl, xr, yb, yt = g.xn[i], g.xn[i + 1], g.yn[k], g.yn[k + 1]
    along_x = np.abs(gx) >= np.abs(gy)
    # along x: [xl, xl + f dx] if the material is to the left, else [xr - f dx, xr]
    x0 = np.where(gx < 0, xl, xr - f * (xr - xl))
    x1 = np.where(gx < 0, xl + f * (xr - xl), xr)
    if g.planar:
        y0 = np.where(gy < 0, yb, yt - f * (yt - yb))
        y1 = np.where(gy < 0, yb + f * (yt - yb), yt)
    else:
        a2, b2 = yb ** 2, yt ** 2
        y0 = np.where(gy < 0, yb, np.sqrt(np.maximum(b2 - f * (b2 - a2), 0.0)))
        y1 = np.where(gy < 0, np.sqrt(a2 + f * (b2 - a2)), yt)
    X0, X1 = np.where(along_x, x0, xl), np.where(along_x, x1, xr)
    Y0, Y1 = np.where(along_x, yb, y0), np.where(along_x, yt, y1)
    return (0.5 * (X0 + X1), 0.5 * (Y0 + Y1), X1 - X0, Y1 - Y0, np.arange(len(k)),
            np.zeros(len(k), int))


def seed_cells(state, store: ParticleStore, m: int, cells, lat, grid, place=0):
    """Particles of material m in the given cells ((k, i) index arrays, ghost-layer indices,
    in row-major order), with the cell's state (creation when a cell enters the band, §6): a
    full cell gets the lattice boxes of lat = (nx_sub, ny_sub); a part-filled one, whose grid
    form does not say where in it the material is, one box against the side where its
    neighbours hold more of it (_side_boxes: exact for an interface along a grid line).
    Returns their keys in the order made (order_keys; grid: the whole grid, place: the
    material's place among those seeded in turn)."""
    k, i = (np.asarray(a) for a in cells)
    keys = [np.zeros(0, np.int64)]
    if len(k) == 0:
        return keys[0]
    full = state.vf[m][k, i] >= 1.0 - FULL
    for kind, (sel, make) in enumerate(
            ((full, lambda kk, ii: _lattice_boxes(state, kk, ii, lat)),
             (~full, lambda kk, ii: _side_boxes(state, m, kk, ii)))):
        if sel.any():
            h = store.hg[:, m, k[sel], i[sel]] if store.nh else None
            boxes = make(k[sel], i[sel])
            _add_boxes(state, store, m, k[sel], i[sel], boxes, h)
            keys.append(order_keys(grid, state.geom, place, kind, lat[0] * lat[1], k[sel],
                                   i[sel], boxes))
    return np.concatenate(keys)
