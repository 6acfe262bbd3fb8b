"""Painting the initial state: the regions, in order, into volume fractions, masses, energies
and node velocities (docs/method.md, "Painting the initial state")."""
from __future__ import annotations

import numpy as np

from .geometry import Geometry
from .scene import Annulus, Circle, Everywhere, HalfPlane, Rect, Scene, unsteady

def cell_fractions(shape, geom: Geometry, subsample: int) -> np.ndarray:
    """True-volume fraction of every interior cell inside `shape` (ny, nx).

    Exact for rectangles (planar and r-z); otherwise the mean over subsample^2 points per cell,
    each weighted by its radius in r-z. A cell that a circle, an annulus or a half-plane holds
    whole, or misses whole (its corners and nearest point say so, with a margin of 1e-9 for the
    round-off of the test), is 1 or 0 without sampling: what its samples would give, exactly.
    """
    G = geom.G
    xl = geom.xn[G:G + geom.nx]
    xr = geom.xn[G + 1:G + geom.nx + 1]
    yb = geom.yn[G:G + geom.ny]
    yt = geom.yn[G + 1:G + geom.ny + 1]
    if isinstance(shape, Rect):
        fx = np.clip(np.minimum(xr, shape.x1) - np.maximum(xl, shape.x0), 0, None) / (xr - xl)
        lo = np.clip(shape.y0, yb, yt)
        hi = np.clip(shape.y1, yb, yt)
        if geom.planar:
            fy = (hi - lo) / (yt - yb)
        else:
            fy = (hi ** 2 - lo ** 2) / (yt ** 2 - yb ** 2)
        return fy[:, None] * fx[None, :]
    if isinstance(shape, Everywhere):
        return np.ones((geom.ny, geom.nx))
    whole = _whole_cells(shape, xl, xr, yb, yt)
    if whole is None:
        return _sampled(shape, geom.planar, subsample, xl[None, :], xr[None, :], yb[:, None],
                        yt[:, None])
    inside, outside = whole
    out = inside.astype(float)
    k, i = np.nonzero(~(inside | outside))
    out[k, i] = _sampled(shape, geom.planar, subsample, xl[i], xr[i], yb[k], yt[k])
    return out


def _sampled(shape, planar, s, xl, xr, yb, yt):
    """The radius-weighted mean of `shape.contains` over s^2 points of each cell (xl, xr, yb,
    yt broadcast against each other)."""
    acc = 0.0
    wsum = 0.0
    for a in range(s):
        x = xl + (a + 0.5) / s * (xr - xl)
        for b in range(s):
            y = yb + (b + 0.5) / s * (yt - yb)
            w = np.ones_like(y) if planar else np.abs(y)
            acc = acc + w * shape.contains(x, y)
            wsum = wsum + w
    return acc / wsum


MARGIN = 1e-9  # _whole_cells: a cell within this (relative) of the boundary is sampled


def _whole_cells(shape, xl, xr, yb, yt):
    """(inside, outside) (ny, nx) booleans: the cells the shape holds whole or misses whole, for
    a circle, an annulus or a half-plane; None for other shapes."""
    if isinstance(shape, (Circle, Annulus)):
        def reach(lo, hi, c):  # the nearest and farthest distance from c over [lo, hi]
            return np.maximum(np.maximum(lo - c, c - hi), 0.0), np.maximum(abs(lo - c),
                                                                          abs(hi - c))
        nx_, fx = reach(xl, xr, shape.xc)
        ny_, fy = reach(yb, yt, shape.yc)
        near = ny_[:, None] ** 2 + nx_[None, :] ** 2
        far = fy[:, None] ** 2 + fx[None, :] ** 2
        lo2, hi2 = (0.0, shape.r ** 2) if isinstance(shape, Circle) else (shape.r0 ** 2,
                                                                            shape.r1 ** 2)
        inside = (near >= lo2 * (1 + MARGIN)) & (far <= hi2 * (1 - MARGIN))  # a disc: lo2 = 0
        outside = (near >= hi2 * (1 + MARGIN)) | (far <= lo2 * (1 - MARGIN))
        return inside, outside
    if isinstance(shape, HalfPlane):
        vx = np.stack([shape.nx * xl, shape.nx * xr])
        vy = np.stack([shape.ny * yb, shape.ny * yt])
        hi = vy.max(0)[:, None] + vx.max(0)[None, :]
        lo = vy.min(0)[:, None] + vx.min(0)[None, :]
        tol = MARGIN * (abs(shape.c) + np.maximum(abs(hi), abs(lo)))
        return hi <= shape.c - tol, lo > shape.c + tol
    return None


def visible_fractions(regions, geom: Geometry, subsample: int, cells):
    """Per region, the fraction of each interior cell where `cells` (ny, nx) whose points it
    is the last region to contain (subsample^2 points per cell, weighted by radius in r-z);
    elsewhere 0."""
    k, i = np.nonzero(cells)
    xl = geom.xn[geom.G + i]
    dx = geom.dxc[geom.G + i]
    yb = geom.yn[geom.G + k]
    dy = geom.dyc[geom.G + k]
    out = [np.zeros((geom.ny, geom.nx)) for _ in regions]
    acc = np.zeros((len(regions), len(k)))
    wsum = np.zeros(len(k))
    s = subsample
    for a in range(s):
        x = xl + (a + 0.5) / s * dx
        for b in range(s):
            y = yb + (b + 0.5) / s * dy
            w = np.ones_like(y) if geom.planar else np.abs(y)
            last = np.full(len(k), -1)
            for j, r in enumerate(regions):
                last[r.shape.contains(x, y)] = j
            for j in range(len(regions)):
                acc[j] += w * (last == j)
            wsum += w
    for j in range(len(regions)):
        out[j][k, i] = acc[j] / wsum
    return out


def rect_pieces(regions, geom: Geometry, k: int, i: int, fr):
    """A cell (k, i) (interior indices) cut only by rectangles, as sub-cells: the x and y edges
    of the regions that cut it (0 < fr[j][k, i] < 1, all Rect) divide the cell into pieces
    each wholly inside or outside every region. Returns (xs, ys, last): the breakpoints along x
    and y and, for each piece (ys row, xs column), the last region holding it (-1: none).
    None if a region that is not a rectangle cuts the cell."""
    xs = [geom.xn[geom.G + i], geom.xn[geom.G + i + 1]]
    ys = [geom.yn[geom.G + k], geom.yn[geom.G + k + 1]]
    for j, r in enumerate(regions):
        f = fr[j][k, i]
        if 0.0 < f < 1.0:
            if not isinstance(r.shape, Rect):
                return None
            xs += [v for v in (r.shape.x0, r.shape.x1) if xs[0] < v < xs[1]]
            ys += [v for v in (r.shape.y0, r.shape.y1) if ys[0] < v < ys[1]]
    xs = np.unique(xs)
    ys = np.unique(ys)
    X = 0.5 * (xs[1:] + xs[:-1])[None, :]
    Y = 0.5 * (ys[1:] + ys[:-1])[:, None]
    last = np.full((len(ys) - 1, len(xs) - 1), -1)
    for j, r in enumerate(regions):
        f = fr[j][k, i]
        if f >= 1.0:
            last[...] = j
        elif f > 0.0:
            last[r.shape.contains(X, Y)] = j
    return xs, ys, last


def piece_measures(xs, ys, planar: bool):
    """The volume (per radian in r-z) of each piece of a rect_pieces grid (rows ys, columns xs)."""
    dy = np.diff(ys) if planar else 0.5 * np.diff(ys ** 2)
    return dy[:, None] * np.diff(xs)[None, :]


def _exact_visible(regions, geom: Geometry, fr, cut):
    """visible_fractions, exactly, in the cells of `cut` cut only by rectangles (rect_pieces);
    returns the cells it did (the rest are left to sampling)."""
    done = np.zeros_like(cut)
    for k, i in zip(*np.nonzero(cut)):
        pieces = rect_pieces(regions, geom, k, i, fr)
        if pieces is None:
            continue
        xs, ys, last = pieces
        w = piece_measures(xs, ys, geom.planar)
        w /= w.sum()
        for j, f in enumerate(fr):
            f[k, i] = w[last == j].sum()
        done[k, i] = True
    return done


def node_velocity(scene: Scene, geom: Geometry, t: float = 0.0, known=None):
    """Node velocity: that of the last region whose shape (at t = 0) contains the node; a
    velocity f(x, y, t) is taken at time t (the initial one at t = 0). known: region index ->
    its function's values at these nodes and t, already evaluated (state.check_velocities)."""
    X, Y = np.meshgrid(geom.xn, geom.yn)
    ux = np.zeros_like(X)
    uy = np.zeros_like(X)
    for j, r in enumerate(scene.regions):
        inside = True if isinstance(r.shape, Everywhere) else r.shape.contains(X, Y)
        if callable(r.velocity):
            if known is not None and j in known:
                vx, vy = known[j]
            else:
                vx, vy = r.velocity(X, Y, t) if unsteady(r.velocity) else r.velocity(X, Y)
            vx = np.broadcast_to(vx, X.shape)
            vy = np.broadcast_to(vy, X.shape)
            if inside is True or np.all(inside):
                ux[...] = vx
                uy[...] = vy
            else:
                ux[inside] = vx[inside]
                uy[inside] = vy[inside]
        elif inside is True:
            ux[...] = r.velocity[0]
            uy[...] = r.velocity[1]
        else:
            ux[inside] = r.velocity[0]
            uy[inside] = r.velocity[1]
    return ux, uy


def _own(a, shape):
    """a as a writable array of its own of this shape (cell_fractions' arrays are new ones)."""
    if a.shape == shape and a.flags.writeable and a.base is None:
        return a
    return np.broadcast_to(a, shape).copy()


def paint(state, scene: Scene, velocities=None):
    """Paint the regions in order into volume fractions, masses and energies; the node
    velocity (velocities: the regions' functions already evaluated at the nodes at t = 0)."""
    g = state.geom
    nm = state.nmat
    vol = g.vol[g.interior]
    vf = np.zeros((nm,) + vol.shape)
    mass = np.zeros_like(vf)
    ie = np.zeros_like(vf)
    fr = [_own(cell_fractions(r.shape, g, scene.numerics.subsample), vol.shape)
          for r in scene.regions]
    # a cell cut by two or more regions: what each covers there is found (the later region
    # on top: exactly where only rectangles cut it, else sampled); covering each earlier one
    # pro rata would make void between two regions that touch inside the cell
    # (docs/decisions.md, "Painting")
    cut = (sum(((0.0 < f) & (f < 1.0)).astype(int) for f in fr) >= 2 if len(fr) >= 2
           else np.zeros(vol.shape, bool))
    if len(fr) >= 2 and cut.any():
        # exact where only rectangles cut the cell, else sampled
        rest = cut & ~_exact_visible(scene.regions, g, fr, cut)
        if rest.any():
            vis = visible_fractions(scene.regions, g, scene.numerics.subsample, rest)
            for f, fv in zip(fr, vis):
                f[rest] = fv[rest]
    for j, r in enumerate(scene.regions):
        f = fr[j]
        if j > 0:  # (nothing is painted under the first region)
            keep = np.where(cut, 1.0, 1.0 - f)
            vf *= keep
            mass *= keep
            ie *= keep
        m = scene.material_index(r.material)
        vf[m] += f
        mass[m] += f * r.rho * vol
        ie[m] += f * r.rho * r.e * vol
    if nm == 1:
        state.rho[g.interior] = mass[0] / vol
        with np.errstate(invalid="ignore", divide="ignore"):
            state.e[g.interior] = np.where(mass[0] > 0, ie[0] / mass[0], 0.0)
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            rho_m = np.where(vf > 0, mass / (vf * vol), 0.0)
            e_m = np.where(mass > 0, ie / mass, 0.0)
        state.vf[(slice(None),) + g.interior] = vf
        state.rho_m[(slice(None),) + g.interior] = rho_m
        state.e_m[(slice(None),) + g.interior] = e_m
        mtot = mass.sum(axis=0)
        state.rho[g.interior] = mtot / vol
        with np.errstate(invalid="ignore", divide="ignore"):
            state.e[g.interior] = np.where(mtot > 0, ie.sum(axis=0) / mtot, 0.0)
    state.ux[...], state.uy[...] = node_velocity(scene, g, 0.0, velocities)
