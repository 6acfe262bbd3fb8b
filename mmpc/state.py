"""The arrays of a run: grid geometry, nodes, cells (per material), the run's books.

Layout (see _lagrange.pyx): C-ordered [k, i] arrays with G ghost layers. Cells (NY, NX), nodes
(NY+1, NX+1), x-faces (NY, NX+1), y-faces (NY+1, NX). Per material m: vf[m], rho_m[m], e_m[m]
(volume fraction, density, specific internal energy); with one material these are views of the
cell arrays rho, e, so a single-material run pays nothing for the per-material layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Rect, Scene, Void, pressure, unsteady

G = 2  # ghost layers


class Geometry:
    """Coordinates and the 1D geometry factors of the fixed rectilinear grid, ghosts included."""

    def __init__(self, grid):
        self.nx, self.ny = grid.nx, grid.ny
        self.planar = grid.geometry == "planar"
        dx, dy = grid.dx, grid.dy
        # node coordinates, ghosts extended with the boundary cell width (mirror images)
        self.xn = grid.x0 + dx * np.arange(-G, grid.nx + G + 1, dtype=float)
        self.yn = grid.y0 + dy * np.arange(-G, grid.ny + G + 1, dtype=float)
        self.xn[G + grid.nx] = grid.x1  # land the far side exactly
        self.yn[G + grid.ny] = grid.y1
        self.dxc = np.diff(self.xn)
        self.dyc = np.diff(self.yn)
        self.xc = 0.5 * (self.xn[1:] + self.xn[:-1])
        self.yc = 0.5 * (self.yn[1:] + self.yn[:-1])
        if self.planar:
            self.ry = np.ones_like(self.yn)
            self.rc = np.ones_like(self.yc)
        else:
            # mirror-symmetric about the axis: |y| (volume per radian = dx dy rc)
            self.ry = np.abs(self.yn)
            self.rc = 0.5 * (np.abs(self.yn[1:]) + np.abs(self.yn[:-1]))
        self.vol = self.dyc[:, None] * self.rc[:, None] * self.dxc[None, :]
        self.interior = (slice(G, G + grid.ny), slice(G, G + grid.nx))
        self.interior_nodes = (slice(G, G + grid.ny + 1), slice(G, G + grid.nx + 1))

    @property
    def shape(self):
        return (self.ny + 2 * G, self.nx + 2 * G)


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


CHECKPOINT_SCHEMA = 2  # the layout of State.checkpoint (1: books and step in the metadata)


@dataclass
class RunBooks:
    """What the run has booked so far: mass (per material and in all) and internal energy out
    through each side (positive = out), the energy the kinetic-energy return's floor added, the
    largest particle count."""
    mass_out: np.ndarray
    ie_out: np.ndarray
    mass_out_m: np.ndarray
    ke_floor_added: float = 0.0
    n_max: int = 0

    @classmethod
    def zero(cls, nmat):
        return cls(np.zeros(4), np.zeros(4), np.zeros((nmat, 4)))


class State:
    """Everything that persists from one step to the next: the fields, the books, the
    particle band bits, t, step and dt_prev (State.checkpoint holds them all). p, cs, q are the
    EOS stage's output at time n (every step makes them again)."""

    def __init__(self, scene: Scene, paint: bool = True):
        self.geom = g = Geometry(scene.grid)
        # node coordinates (X, Y) of a pure Lagrangian run's moved mesh (remap off), else None
        self.mesh_xy = None
        nm = len(scene.materials)
        NY, NX = g.shape
        z = lambda *s: np.zeros(s)
        self.nmat = nm
        # cells, time n (Lagrangian and remap stages update rho, e in place)
        self.rho, self.e, self.p, self.cs, self.q = (z(NY, NX) for _ in range(5))
        self.ux, self.uy = z(NY + 1, NX + 1), z(NY + 1, NX + 1)  # nodes, time n
        if nm == 1:
            self.vf = np.ones((1, NY, NX))
            self.rho_m = self.rho[None]
            self.e_m = self.e[None]
        else:
            self.vf, self.rho_m, self.e_m = (z(nm, NY, NX) for _ in range(3))
        self.books = RunBooks.zero(nm)
        if scene.particles.active:
            # bit m: material m lives on particles in that cell (ghosts: 0, never particles)
            self.pband = np.zeros((NY, NX), np.int32)
        self.t = 0.0
        self.step = 0
        self.dt_prev = 0.0
        if paint:
            self.paint(scene)

    FIELDS = ("rho", "e", "ux", "uy", "vf", "rho_m", "e_m")

    def arrays(self):
        """The fields (ghosts included) a checkpoint must hold to continue bit for bit."""
        return {k: getattr(self, k) for k in self.FIELDS}

    def checkpoint(self):
        """Everything that persists between steps, as named arrays (schema CHECKPOINT_SCHEMA)."""
        b = self.books
        out = dict(self.arrays(), _schema=np.int64(CHECKPOINT_SCHEMA), _t=np.float64(self.t),
                   _step=np.int64(self.step), _dt_prev=np.float64(self.dt_prev),
                   _mass_out=b.mass_out, _ie_out=b.ie_out, _mass_out_m=b.mass_out_m,
                   _ke_floor=np.float64(b.ke_floor_added), _n_max=np.int64(b.n_max))
        if hasattr(self, "pband"):
            out["_pband"] = self.pband
        if hasattr(self, "p0"):
            out["_p0"] = self.p0
        return out

    @classmethod
    def from_checkpoint(cls, scene: Scene, arrays):
        """The state a checkpoint holds (nothing painted)."""
        s = cls(scene, paint=False)
        for k in cls.FIELDS:
            getattr(s, k)[...] = arrays[k]
        s.t, s.step = float(arrays["_t"]), int(arrays["_step"])
        s.dt_prev = float(arrays["_dt_prev"])
        s.books = RunBooks(np.array(arrays["_mass_out"], float), np.array(arrays["_ie_out"], float),
                           np.array(arrays["_mass_out_m"], float),
                           float(arrays["_ke_floor"]), int(arrays["_n_max"]))
        if hasattr(s, "pband"):
            s.pband[...] = arrays["_pband"]
        if "_p0" in arrays:
            s.p0 = np.array(arrays["_p0"])
        return s

    def paint(self, scene: Scene):
        """Paint the regions in order into volume fractions, masses and energies."""
        g = self.geom
        nm = self.nmat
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
            self.rho[g.interior] = mass[0] / vol
            self.e[g.interior] = e_m[0]
        else:
            self.vf[(slice(None),) + g.interior] = vf
            self.rho_m[(slice(None),) + g.interior] = rho_m
            self.e_m[(slice(None),) + g.interior] = e_m
            mtot = mass.sum(axis=0)
            self.rho[g.interior] = mtot / vol
            with np.errstate(invalid="ignore", divide="ignore"):
                self.e[g.interior] = np.where(mtot > 0, ie.sum(axis=0) / mtot, 0.0)
        self.ux[...], self.uy[...] = node_velocity(scene, g)

    # ------------------------------------------------------------------ totals
    def mass(self):
        g = self.geom
        return float(np.sum(self.rho[g.interior] * g.vol[g.interior]))

    def material_mass(self, m):
        g = self.geom
        I = (m,) + g.interior
        return float(np.sum(self.vf[I] * self.rho_m[I] * g.vol[g.interior]))

    def material_internal_energy(self, m):
        g = self.geom
        I = (m,) + g.interior
        return float(np.sum(self.vf[I] * self.rho_m[I] * self.e_m[I] * g.vol[g.interior]))

    def internal_energy(self):
        g = self.geom
        return float(np.sum(self.rho[g.interior] * self.e[g.interior] * g.vol[g.interior]))

    def kinetic_energy(self):
        """Each cell's mass is shared 1/4 to each corner node: KE = sum m_c/4 sum_corners u^2/2."""
        return float(np.sum(self.kinetic_energy_cells()))

    def kinetic_energy_cells(self):
        """Per interior cell: m_c / 4 * sum over its corners of u^2 / 2."""
        g = self.geom
        m = (self.rho * g.vol)[g.interior]
        u2 = self.ux ** 2 + self.uy ** 2
        k, i = g.interior
        ks, ke = k.start, k.stop
        is_, ie = i.start, i.stop
        corners = (u2[ks:ke, is_:ie] + u2[ks + 1:ke + 1, is_:ie]
                   + u2[ks:ke, is_ + 1:ie + 1] + u2[ks + 1:ke + 1, is_ + 1:ie + 1])
        return m * corners / 8.0


def cell_pressure(state: "State", scene: Scene) -> np.ndarray:
    """Sum over the materials of vf * P(rho_m, e_m) in every cell, ghosts included."""
    p = np.zeros_like(state.rho)
    for m, mat in enumerate(scene.materials):
        if isinstance(mat.eos, Void):
            continue
        vf = state.vf[m]
        with np.errstate(all="ignore"):
            p += np.where(vf > 0, vf * pressure(mat.eos, state.rho_m[m], state.e_m[m]), 0.0)
    return p
