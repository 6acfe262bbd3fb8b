"""The arrays of a run: nodes, cells (per material), the run's books, on the grid of
mmpc/geometry.py; painted by mmpc/paint.py.

Layout (see _lagrange.pyx): C-ordered [k, i] arrays with G ghost layers. Cells (NY, NX), nodes
(NY+1, NX+1), x-faces (NY, NX+1), y-faces (NY+1, NX). Per material m: vf[m], rho_m[m], e_m[m]
(volume fraction, density, specific internal energy); with one material these are views of the
cell arrays rho, e, so a single-material run pays nothing for the per-material layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import G, Geometry, ghosts  # noqa: F401 (mmpc.state.G, the ghost layers)
from .paint import cell_fractions, paint
from .scene import Everywhere, Scene, SceneError, Void, pressure, unsteady


CHECKPOINT_SCHEMA = 2  # the layout of State.checkpoint (1: books and step in the metadata)


@dataclass
class RunBooks:
    """What the run has booked so far: mass (per material and in all) and internal energy out
    through each side (positive = out), the energy the kinetic-energy return's floor added, the
    largest particle count; mass0_m: each material's mass when the first step starts (what is
    there plus what has left is that: checks.invariants)."""
    mass_out: np.ndarray
    ie_out: np.ndarray
    mass_out_m: np.ndarray
    ke_floor_added: float = 0.0
    n_max: int = 0
    mass0_m: np.ndarray = None

    @classmethod
    def zero(cls, nmat):
        return cls(np.zeros(4), np.zeros(4), np.zeros((nmat, 4)), mass0_m=np.zeros(nmat))


class State:
    """Everything that persists from one step to the next: the fields, the books, the
    particle band bits, t, step and dt_prev (State.checkpoint holds them all). p, cs, q are the
    EOS stage's output at time n (every step makes them again)."""

    def __init__(self, scene: Scene, paint: bool = True, geom: Geometry | None = None):
        # geom: a block's (one rank's, mmpc/parallel: nothing painted); else the whole grid
        self.geom = g = geom if geom is not None else Geometry(scene.grid,
                                                                       ghosts=ghosts(scene))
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
                   _ke_floor=np.float64(b.ke_floor_added), _n_max=np.int64(b.n_max),
                   _mass0_m=b.mass0_m)
        if hasattr(self, "pband"):
            out["_pband"] = self.pband
        if hasattr(self, "p0"):
            out["_p0"] = self.p0
        return out

    @classmethod
    def from_checkpoint(cls, scene: Scene, arrays, geom: Geometry | None = None):
        """The state a checkpoint holds (nothing painted); geom: of the block a rank's
        checkpoint piece holds (else the whole grid's)."""
        s = cls(scene, paint=False, geom=geom)
        for k in cls.FIELDS:
            a = getattr(s, k)
            if np.shape(arrays[k]) != a.shape:
                raise SceneError(
                    f"--restart: the checkpoint's {k} is {'x'.join(map(str, np.shape(arrays[k])))}"
                    f", this run's {'x'.join(map(str, a.shape))} ({s.geom.G} ghost layers): a "
                    "PPM run's checkpoint from before PPM kept 4 ghost layers, or another "
                    "grid's; start the run again")
            a[...] = arrays[k]
        s.t, s.step = float(arrays["_t"]), int(arrays["_step"])
        s.dt_prev = float(arrays["_dt_prev"])
        s.books = RunBooks(np.array(arrays["_mass_out"], float), np.array(arrays["_ie_out"], float),
                           np.array(arrays["_mass_out_m"], float),
                           float(arrays["_ke_floor"]), int(arrays["_n_max"]))
        # (a checkpoint without the initial masses: what is there plus what has left)
        s.books.mass0_m = (np.array(arrays["_mass0_m"], float) if "_mass0_m" in arrays else
                           s.material_masses() + s.books.mass_out_m.sum(axis=1))
        if hasattr(s, "pband"):
            s.pband[...] = arrays["_pband"]
        if "_p0" in arrays:
            s.p0 = np.array(arrays["_p0"])
        return s

    def paint(self, scene: Scene, domain=None):
        """Paint the regions in order into volume fractions, masses and energies (mmpc/paint.py),
        once the regions are known to cover every cell (check_coverage) and their velocity
        functions to give finite real velocities at the nodes (check_velocities). domain: the
        run's decomposition (mmpc/parallel) when this is a rank's block: the rank paints its
        block alone (every cell and node from its own coordinates: the whole grid's values bit
        for bit), the checks said for the whole grid on every rank (collective)."""
        check_coverage(scene, self.geom, domain)
        paint(self, scene, check_velocities(scene, self.geom, domain))

    # ------------------------------------------------------------------ totals
    # total: how a per-cell array of the interior becomes the grid's total (Domain.cell_sum
    # on a rank's block: the whole grid's sum on every rank, bit for bit); by default np.sum
    def mass(self, total=None):
        g = self.geom
        return cell_total(total, self.rho[g.interior] * g.vol[g.interior])

    def material_mass(self, m, total=None):
        g = self.geom
        I = (m,) + g.interior
        return cell_total(total, self.vf[I] * self.rho_m[I] * g.vol[g.interior])

    def material_masses(self, total=None):
        """Every material's mass (one material: the cells')."""
        if self.nmat == 1:
            return np.array([self.mass(total)])
        return np.array([self.material_mass(m, total) for m in range(self.nmat)])

    def material_internal_energy(self, m, total=None):
        g = self.geom
        I = (m,) + g.interior
        return cell_total(total, self.vf[I] * self.rho_m[I] * self.e_m[I] * g.vol[g.interior])

    def internal_energy(self, total=None):
        g = self.geom
        return cell_total(total, self.rho[g.interior] * self.e[g.interior] * g.vol[g.interior])

    def kinetic_energy(self, total=None):
        """Each cell's mass is shared 1/4 to each corner node: KE = sum m_c/4 sum_corners u^2/2."""
        return cell_total(total, self.kinetic_energy_cells())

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


def cell_total(total, cells):
    """The grid's total of a per-cell array of the interior: total(cells) (Domain.cell_sum), or
    np.sum's."""
    return float(np.sum(cells)) if total is None else total(cells)


def check_coverage(scene: Scene, geom: Geometry, domain=None):
    """Refuse (SceneError, one line) a region that covers no cell of the grid, and regions that
    leave cells uncovered (their volume fractions would sum to 0), naming how many and one.
    A cell centre inside a shape settles it; only shapes that hold no centre, or cells no
    centre of which is held, are sampled as painting samples them (cell_fractions). domain:
    geom is a rank's block; what each block finds is put together (collective), so the line
    is the one process's."""
    facts = _on_every_rank(domain, lambda: _coverage(scene, geom))
    for j, r in enumerate(scene.regions):
        if not any(f[0][j] for f in facts):
            gr = scene.grid
            raise SceneError(f"region {j + 1} ({r.material}, {r.shape}): covers no cell of "
                             f"the grid [{gr.x0}, {gr.x1}] x [{gr.y0}, {gr.y1}]")
    n = sum(f[1] for f in facts)
    if n:
        k, i, x, y = min(f[2] for f in facts if f[1])
        raise SceneError(f"regions: {n} of {scene.grid.nx * scene.grid.ny} cells are covered by "
                         f"no region, e.g. cell ({i}, {k}) at ({x:.6g}, {y:.6g}); start with a "
                         "region over Everywhere()")


def _on_every_rank(domain, fn):
    """[fn()] with one process; under mpiexec every rank's fn() in rank order on every rank (a
    failure on any rank raised on every rank: Domain.each)."""
    return [fn()] if domain is None else domain.each(fn)


def _coverage(scene: Scene, geom: Geometry):
    """(whether each region covers a cell of geom's, the cells no region covers, the first of
    them in row order as (k, i, x, y) in the whole grid's indices, or None)."""
    g = geom
    X, Y = np.meshgrid(g.xc[g.G:g.G + g.nx], g.yc[g.G:g.G + g.ny])
    covered = np.zeros(X.shape, bool)
    fractions = {}

    def fraction(j, r):
        if j not in fractions:
            fractions[j] = cell_fractions(r.shape, g, scene.numerics.subsample)
        return fractions[j]

    touches = []
    for j, r in enumerate(scene.regions):
        if isinstance(r.shape, Everywhere):
            covered[...] = True
            touches.append(True)
            continue
        inside = np.broadcast_to(np.asarray(r.shape.contains(X, Y), bool), X.shape)
        touches.append(bool(inside.any()) or bool((fraction(j, r) > 0).any()))
        covered |= inside
    if covered.all():
        return touches, 0, None
    for j, r in enumerate(scene.regions):
        covered |= fraction(j, r) > 0
    n = int((~covered).sum())
    if not n:
        return touches, 0, None
    k, i = (int(a[0]) for a in np.nonzero(~covered))
    k0, i0 = g.origin
    return touches, n, (k + k0, i + i0, float(X[k, i]), float(Y[k, i]))


VELOCITY_TIMES = 5  # the times in [0, t_end] a velocity f(x, y, t) is tried at before a run


def check_velocities(scene: Scene, geom: Geometry, domain=None):
    """Refuse (SceneError, one line) a region's velocity function that raises or does not give
    a pair (ux, uy) of finite real numbers or node arrays, tried at the nodes as painting and
    the frozen field evaluate it: f(x, y) once, f(x, y, t) at VELOCITY_TIMES times from 0 to
    t_end. Returns each such region's velocity at the nodes at t = 0 (by region index), the
    values painting would evaluate again. domain: geom is a rank's block, whose nodes the rank
    tries (collective: a refusal on one rank is said on every rank, its counts the block's)."""
    at0 = {}
    _on_every_rank(domain, lambda: at0.update(_velocities(scene, geom)))
    return at0


def _velocities(scene: Scene, geom: Geometry):
    X, Y = np.meshgrid(geom.xn, geom.yn)
    at0 = {}
    for j, r in enumerate(scene.regions):
        f = r.velocity
        if not callable(f):
            continue
        timed = unsteady(f)
        code = getattr(f, "__code__", None)
        name = (f"region {j + 1} ({r.material}): velocity {getattr(f, '__name__', 'f')}"
                f"(x, y{', t' if timed else ''})"
                + (f" of {code.co_filename}:{code.co_firstlineno}" if code else ""))
        for t in (np.linspace(0.0, scene.control.t_end, VELOCITY_TIMES) if timed else (0.0,)):
            where = name + (f" at t = {t:.6g}" if timed else "")
            try:
                with np.errstate(all="ignore"):
                    out = f(X, Y, t) if timed else f(X, Y)
            except Exception as e:
                raise SceneError(f"{where} raised {type(e).__name__}: {e}") from None
            _check_velocity_value(where, out, X.shape)
            if t == 0.0:
                at0[j] = tuple(out)
    return at0


def _check_velocity_value(where, out, shape):
    what = type(out).__name__ + (f" of shape {np.shape(out)}" if hasattr(out, "shape") else "")
    try:
        pair = list(out) if not isinstance(out, (str, bytes)) else None
    except TypeError:
        pair = None
    if pair is None or len(pair) != 2:
        raise SceneError(f"{where}: expected a pair (ux, uy) of numbers or node arrays, got "
                         f"{what}")
    for c, v in zip(("ux", "uy"), pair):
        a = np.asarray(v) if not isinstance(v, (str, bytes)) else np.asarray(v, object)
        if a.dtype.kind == "c":
            raise SceneError(f"{where}: {c} is complex, expected real numbers")
        if a.dtype.kind not in "iuf":
            raise SceneError(f"{where}: {c}: expected numbers, got {type(v).__name__}")
        try:
            np.broadcast_to(a, shape)
        except ValueError:
            raise SceneError(f"{where}: {c} has shape {a.shape}, expected a number or the "
                             f"nodes' shape {shape}") from None
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        if bad:
            raise SceneError(f"{where}: {c} is not finite (nan or inf) at {bad} of "
                             f"{np.size(a)} points")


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
