"""Painting the initial state: the regions, in order, into volume fractions, masses, energies
and node velocities (docs/method.md, "Painting the initial state")."""
from __future__ import annotations

import numpy as np

from .geometry import G, Geometry
from .scene import Rect, Scene, unsteady

def cell_fractions(shape, geom: Geometry, subsample: int) -> np.ndarray:
    """True-volume fraction of every interior cell inside `shape` (ny, nx).

    Exact for rectangles (planar and r-z); otherwise the mean over subsample^2 points per cell,
    each weighted by its radius in r-z.
    """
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
    s = subsample
    acc = np.zeros((geom.ny, geom.nx))
    wsum = np.zeros((geom.ny, 1))
    for a in range(s):
        x = xl + (a + 0.5) / s * (xr - xl)
        for b in range(s):
            y = yb + (b + 0.5) / s * (yt - yb)
            w = np.ones_like(y) if geom.planar else np.abs(y)
            acc += w[:, None] * shape.contains(x[None, :], y[:, None])
            wsum += w[:, None]
    return acc / wsum


def visible_fractions(regions, geom: Geometry, subsample: int, cells):
    """Per region, the fraction of each interior cell where `cells` (ny, nx) whose points it
    is the last region to contain (subsample^2 points per cell, weighted by radius in r-z);
    elsewhere 0."""
    k, i = np.nonzero(cells)
    xl = geom.xn[G + i]
    dx = geom.dxc[G + i]
    yb = geom.yn[G + k]
    dy = geom.dyc[G + k]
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


def node_velocity(scene: Scene, geom: Geometry, t: float = 0.0):
    """Node velocity: that of the last region whose shape (at t = 0) contains the node; a
    velocity f(x, y, t) is taken at time t (the initial one at t = 0)."""
    X, Y = np.meshgrid(geom.xn, geom.yn)
    ux = np.zeros_like(X)
    uy = np.zeros_like(X)
    for r in scene.regions:
        inside = r.shape.contains(X, Y)
        if callable(r.velocity):
            vx, vy = r.velocity(X, Y, t) if unsteady(r.velocity) else r.velocity(X, Y)
            vx = np.broadcast_to(vx, X.shape)
            vy = np.broadcast_to(vy, X.shape)
            ux[inside] = vx[inside]
            uy[inside] = vy[inside]
        else:
            ux[inside] = r.velocity[0]
            uy[inside] = r.velocity[1]
    return ux, uy


def paint(state, scene: Scene):
    """Paint the regions in order into volume fractions, masses and energies."""
    g = state.geom
    nm = state.nmat
    vol = g.vol[g.interior]
    vf = np.zeros((nm,) + vol.shape)
    mass = np.zeros_like(vf)
    ie = np.zeros_like(vf)
    fr = [np.broadcast_to(cell_fractions(r.shape, g, scene.numerics.subsample),
                          vol.shape).copy() for r in scene.regions]
    # a cell cut by two or more regions: what each covers there is sampled (the later
    # region on top); covering each earlier one pro rata would make void between two
    # regions that touch inside the cell (docs/decisions.md, "Painting")
    cut = sum(((0.0 < f) & (f < 1.0)).astype(int) for f in fr) >= 2
    if cut.any():
        vis = visible_fractions(scene.regions, g, scene.numerics.subsample, cut)
        for f, fv in zip(fr, vis):
            f[cut] = fv[cut]
    for j, r in enumerate(scene.regions):
        f = fr[j]
        keep = np.where(cut, 1.0, 1.0 - f)
        vf *= keep
        mass *= keep
        ie *= keep
        m = scene.material_index(r.material)
        vf[m] += f
        mass[m] += f * r.rho * vol
        ie[m] += f * r.rho * r.e * vol
    with np.errstate(invalid="ignore", divide="ignore"):
        rho_m = np.where(vf > 0, mass / (vf * vol), 0.0)
        e_m = np.where(mass > 0, ie / mass, 0.0)
    if nm == 1:
        state.rho[g.interior] = mass[0] / vol
        state.e[g.interior] = e_m[0]
    else:
        state.vf[(slice(None),) + g.interior] = vf
        state.rho_m[(slice(None),) + g.interior] = rho_m
        state.e_m[(slice(None),) + g.interior] = e_m
        mtot = mass.sum(axis=0)
        state.rho[g.interior] = mtot / vol
        with np.errstate(invalid="ignore", divide="ignore"):
            state.e[g.interior] = np.where(mtot > 0, ie.sum(axis=0) / mtot, 0.0)
    state.ux[...], state.uy[...] = node_velocity(scene, g)
