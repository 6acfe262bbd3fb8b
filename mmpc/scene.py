"""What a user writes: the scene -- grid, materials (mmpc/eos.py), regions of shapes
(mmpc/shapes.py), boundaries, run control, numerics, effects, particles.

Every class is a frozen dataclass validated on construction (mmpc/validate.py); a bad value
raises `SceneError` with one line naming the field and the allowed range. Everything a scene
is made of can be imported from here (and from mmpc).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Optional, Tuple, Union

from .history import names as history_names
from .eos import EOS, IdealGas, Material, ThreeTerm, Void, pressure  # noqa: F401
from .shapes import (Annulus, Circle, Everywhere, HalfPlane, Predicate, Rect,  # noqa: F401
                     Shape)
from .validate import SceneError, _choice, _num, _vec2, unsteady  # noqa: F401


@dataclass(frozen=True)
class Region:
    """Paint `material` with density rho, specific internal energy e and velocity over `shape`.
    Regions are painted in order; a later region covers the earlier ones."""
    shape: Shape
    material: str
    rho: float
    e: float = 0.0
    velocity: Union[Tuple[float, float], Callable] = (0.0, 0.0)

    def __post_init__(self):
        if not isinstance(self.shape, Shape):
            raise SceneError(f"region {self.material}: shape must be a Shape, got {self.shape!r}")
        _num(f"region {self.material}: rho", self.rho, lo=0.0)
        _num(f"region {self.material}: e", self.e)
        object.__setattr__(self, "velocity", _vec2(f"region {self.material}: velocity",
                                                   self.velocity))


# ---------------------------------------------------------------------------------- grid etc.
@dataclass(frozen=True)
class Grid:
    """Fixed rectilinear grid on [x0, x1] x [y0, y1]; axisymmetric: Ox is the axis, y = radius."""
    x0: float
    x1: float
    y0: float
    y1: float
    nx: int
    ny: int
    geometry: str = "planar"

    def __post_init__(self):
        object.__setattr__(self, "nx", _num("nx", self.nx, lo=1, integer=True))
        object.__setattr__(self, "ny", _num("ny", self.ny, lo=1, integer=True))
        for n in ("x0", "x1", "y0", "y1"):
            _num(n, getattr(self, n))
        if not self.x0 < self.x1:
            raise SceneError(f"x1: must exceed x0 = {self.x0}, got {self.x1}")
        if not self.y0 < self.y1:
            raise SceneError(f"y1: must exceed y0 = {self.y0}, got {self.y1}")
        _choice("geometry", self.geometry, ("planar", "axisymmetric"))
        if self.geometry == "axisymmetric" and self.y0 < 0:
            raise SceneError(f"y0: the radius must be >= 0 in axisymmetric geometry, got {self.y0}")

    @property
    def dx(self):
        return (self.x1 - self.x0) / self.nx

    @property
    def dy(self):
        return (self.y1 - self.y0) / self.ny


BOUNDARY_KINDS = ("wall", "symmetry", "axis", "inflow", "outflow", "pressure")


@dataclass(frozen=True)
class Boundary:
    """One side. wall/symmetry/axis reflect; inflow holds a given state and velocity; outflow is
    zero gradient; pressure holds a given pressure (a free surface for pressure = 0)."""
    kind: str = "wall"
    material: Optional[str] = None
    rho: float = 0.0
    e: float = 0.0
    velocity: Tuple[float, float] = (0.0, 0.0)
    pressure: float = 0.0

    def __post_init__(self):
        _choice("boundary kind", self.kind, BOUNDARY_KINDS)
        if self.kind == "inflow":
            _num("inflow rho", self.rho, lo=0.0, lo_open=True)
        _num("boundary e", self.e)
        _num("boundary pressure", self.pressure)
        object.__setattr__(self, "velocity", _vec2("boundary velocity", self.velocity))

    @property
    def reflective(self):
        return self.kind in ("wall", "symmetry", "axis")


@dataclass(frozen=True)
class Boundaries:
    left: Boundary = Boundary()
    right: Boundary = Boundary()
    bottom: Boundary = Boundary()
    top: Boundary = Boundary()

    def __post_init__(self):
        for side in ("left", "right", "bottom", "top"):
            b = getattr(self, side)
            if isinstance(b, str):
                object.__setattr__(self, side, Boundary(b))
            elif not isinstance(b, Boundary):
                raise SceneError(f"boundary {side}: expected a Boundary or a kind, got {b!r}")

    def sides(self):
        return (self.left, self.right, self.bottom, self.top)


@dataclass(frozen=True)
class Control:
    """Run control. outputs: number of evenly spaced snapshots after t = 0 (the last at t_end)."""
    t_end: float
    cfl: float = 0.5
    outputs: int = 10
    dt_init: Optional[float] = None
    dt_max: Optional[float] = None
    max_steps: int = 10_000_000

    def __post_init__(self):
        _num("t_end", self.t_end, lo=0.0, lo_open=True)
        _num("cfl", self.cfl, lo=0.0, hi=1.0, lo_open=True)
        object.__setattr__(self, "outputs", _num("outputs", self.outputs, lo=1, integer=True))
        if self.dt_init is not None:
            _num("dt_init", self.dt_init, lo=0.0, lo_open=True)
        if self.dt_max is not None:
            _num("dt_max", self.dt_max, lo=0.0, lo_open=True)
        _num("max_steps", self.max_steps, lo=1, integer=True)

    def output_times(self):
        """Evenly spaced, the last exactly t_end."""
        n = self.outputs
        return [self.t_end * (j + 1) / n if j + 1 < n else self.t_end for j in range(n)]


@dataclass(frozen=True)
class Numerics:
    """Scheme choices. remap_order 1 = donor cell, 2 = van Leer-limited (default), 3 = PPM
    (Colella & Woodward 1984; docs/method.md, "PPM remap").
    Viscosity q = rho (q_quad J^2 + q_lin c |J|) in compression. dvol_max: largest relative
    volume change per step; dt_growth: largest ratio of consecutive steps; subsample: points per
    cell side for volume fractions of curved region boundaries."""
    remap_order: int = 2
    q_quad: float = 1.0
    q_lin: float = 0.2
    dvol_max: float = 0.5
    dt_growth: float = 1.5
    subsample: int = 16
    ke_fix: bool = True
    ke_floor: bool = True  # KE return, particles' formula (2): ideal-gas e never below 0 (booked)
    hourglass: float = 0.1  # viscous hourglass damping of pure Lagrangian runs (remap off)

    def __post_init__(self):
        _choice("remap_order", self.remap_order, (1, 2, 3))
        _num("q_quad", self.q_quad, lo=0.0)
        _num("q_lin", self.q_lin, lo=0.0)
        _num("dvol_max", self.dvol_max, lo=0.0, hi=1.0, lo_open=True)
        _num("dt_growth", self.dt_growth, lo=1.0)
        _num("subsample", self.subsample, lo=1, integer=True)
        if not isinstance(self.ke_fix, bool):
            raise SceneError(f"ke_fix: expected true or false, got {self.ke_fix!r}")
        _num("hourglass", self.hourglass, lo=0.0, hi=1.0)
        if not isinstance(self.ke_floor, bool):
            raise SceneError(f"ke_floor: expected true or false, got {self.ke_floor!r}")


@dataclass(frozen=True)
class Effects:
    """Which physics a scene runs. None: the engine infers it (and says so in --explain).

    gas_dynamics: pressure forces and PdV work (off: pure advection by a frozen velocity field,
    no EOS, viscosity, forces or momentum remap). viscosity: artificial viscosity in compression.
    remap: the Eulerian remap after each Lagrangian stage (off: a pure Lagrangian run, the mesh
    moving with the flow; each cell must hold one material, no particles, no inflow).
    """
    gas_dynamics: Optional[bool] = None
    viscosity: bool = True
    remap: bool = True

    def __post_init__(self):
        if self.gas_dynamics not in (None, True, False):
            raise SceneError(f"gas_dynamics: expected true, false or None, got {self.gas_dynamics!r}")
        if not isinstance(self.viscosity, bool):
            raise SceneError(f"viscosity: expected true or false, got {self.viscosity!r}")
        if not isinstance(self.remap, bool):
            raise SceneError(f"remap: expected true or false, got {self.remap!r}")
        if not self.remap and self.gas_dynamics is False:
            raise SceneError("remap: off needs gas dynamics (without either nothing moves)")


METHODS = ("grid", "mpm", "pic")


@dataclass(frozen=True)
class Particles:
    """Marker particles. method: grid (none), mpm (monotone particle method), pic (classical
    particle-in-cell). materials: the names that carry particles under mpm/pic. ppc: particles
    per cell at seeding (s x s for a perfect square, else ppc x 1). Merging (§7,
    _pmerge.pyx): pieces of one particle that form a box again; besides, smaller than
    min_volume of the cell volume, more than max_per_cell (0: 4 ppc) in a cell, or (if > 0)
    closer than merge_distance cell widths. Momentum correction (§2.2, off by default:
    docs/decisions.md): lambda outside lam_range is not applied (the stability guard). history: named Lagrangian
    history variables carried by the particles (mmpc.history.RULES); burn = (k, P_ref, m) of
    the burn_fraction rate law."""
    method: str = "grid"
    materials: Tuple[str, ...] = ()
    ppc: int = 1
    max_per_cell: int = 0
    merge_distance: float = 0.0
    min_volume: float = 1e-6
    lam_range: Tuple[float, float] = (0.5, 2.0)
    momentum_correction: bool = False
    lattice: Optional[Tuple[int, int]] = None  # (along x, along y); default from ppc
    coverage: str = "all"  # all: wherever the material is; band: only near interfaces (§6)
    history: Tuple[str, ...] = ()
    burn: Tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self):
        if isinstance(self.history, str):
            object.__setattr__(self, "history", tuple(h for h in self.history.split(",") if h))
        object.__setattr__(self, "history", tuple(h.strip() for h in self.history))
        base = history_names(self.history)
        if len(set(base)) != len(base):
            raise SceneError(f"history: each variable once, got {', '.join(self.history)}")
        try:
            k, pref, mexp = self.burn
        except (TypeError, ValueError):
            raise SceneError(f"burn: expected (k, P_ref, m), got {self.burn!r}") from None
        _num("burn[0] (k)", k, lo=0.0)
        _num("burn[1] (P_ref)", pref, lo=0.0, lo_open=True)
        _num("burn[2] (m)", mexp, lo=0.0, hi=10.0)
        _choice("method", self.method, METHODS)
        object.__setattr__(self, "materials", tuple(self.materials))
        _num("ppc", self.ppc, lo=1, hi=64, integer=True)
        _choice("coverage", self.coverage, ("all", "band"))
        _num("max_per_cell", self.max_per_cell, lo=0, integer=True)
        _num("merge_distance", self.merge_distance, lo=0.0, hi=1.0)
        _num("min_volume", self.min_volume, lo=0.0, hi=1.0)
        if self.lattice is not None:
            a, b = self.lattice
            if _num("lattice[0]", a, lo=1, integer=True) * _num("lattice[1]", b, lo=1,
                                                                  integer=True) != self.ppc:
                raise SceneError(f"lattice: {self.lattice} does not hold ppc = {self.ppc}")
        lo, hi = self.lam_range
        if not (0 < _num("lam_range[0]", lo) <= 1.0 <= _num("lam_range[1]", hi)):
            raise SceneError(f"lam_range: need 0 < lo <= 1 <= hi, got {self.lam_range}")

    @property
    def active(self):
        return self.method != "grid" and bool(self.materials)

    @property
    def nmax(self):
        return self.max_per_cell or 4 * self.ppc


# the material a PIC scene gains for the holes its whole particles leave (Scene, _particles)
PIC_VOID = "pic_void"


@dataclass(frozen=True)
class Scene:
    grid: Grid
    materials: Tuple[Material, ...]
    regions: Tuple[Region, ...]
    control: Control
    boundaries: Boundaries = Boundaries()
    numerics: Numerics = Numerics()
    effects: Effects = Effects()
    particles: Particles = Particles()
    name: str = "scene"
    params: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "materials", tuple(self.materials))
        object.__setattr__(self, "regions", tuple(self.regions))
        if not self.materials:
            raise SceneError("materials: a scene needs at least one material")
        names = [m.name for m in self.materials]
        if len(set(names)) != len(names):
            raise SceneError(f"materials: names must be unique, got {names}")
        if not self.regions:
            raise SceneError("regions: a scene needs at least one region (start with Everywhere())")
        for r in self.regions:
            if r.material not in names:
                raise SceneError(f"region material: unknown material {r.material!r}, "
                                 f"allowed one of {', '.join(names)}")
            if isinstance(self.materials[names.index(r.material)].eos, IdealGas) and r.e < 0:
                # P = (gamma - 1) rho e: an ideal gas's energy below 0 is a negative pressure
                raise SceneError(f"region {r.material}: e: got {r.e!r}, allowed [0.0, inf) "
                                 "(an ideal gas)")
        g = self.grid
        for side, b in zip(("left", "right", "bottom", "top"), self.boundaries.sides()):
            if b.kind == "axis" and not (side == "bottom" and g.geometry == "axisymmetric"
                                         and g.y0 == 0.0):
                raise SceneError(f"boundary {side}: 'axis' is only the bottom side y0 = 0 of an "
                                 "axisymmetric grid")
            if b.kind == "inflow" and b.material is not None and b.material not in names:
                raise SceneError(f"boundary {side}: unknown material {b.material!r}")
            if b.kind == "inflow" and b.material is None and len(
                    [n for n in names if n != PIC_VOID]) > 1:
                raise SceneError(f"boundary {side}: an inflow needs its material, one of "
                                 f"{', '.join(names)}")
            if b.kind == "inflow" and isinstance(
                    self.materials[names.index(b.material or names[0])].eos, Void):
                raise SceneError(f"boundary {side}: void cannot flow in")
            if b.kind == "inflow" and isinstance(
                    self.materials[names.index(b.material or names[0])].eos, IdealGas) and b.e < 0:
                raise SceneError(f"boundary {side}: e: got {b.e!r}, allowed [0.0, inf) (an "
                                 "ideal gas)")
        if self.particles.active and self.particles.coverage == "band" and len(names) < 2:
            raise SceneError("particles: band coverage needs an interface, and this scene has "
                             "one material; use coverage all")
        if not self.effects.remap:
            if self.particles.active:
                raise SceneError("remap off: particles live in the remap; use --method grid")
            for side, b in zip(("left", "right", "bottom", "top"), self.boundaries.sides()):
                if b.kind == "inflow":
                    raise SceneError(f"remap off: boundary {side} is an inflow, which needs the "
                                     "remap (a Lagrangian mesh cannot take in material)")
            for m in self.materials:
                if isinstance(m.eos, Void):
                    raise SceneError(f"remap off: void ({m.name!r}) cannot be meshed; use a "
                                     "free boundary (outflow) instead")
        if self.particles.history and not self.particles.active:
            raise SceneError("history: variables live on particles; this run has none (use "
                             "--method mpm or pic on a case with particle materials)")
        for pm in self.particles.materials:
            if pm not in names:
                raise SceneError(f"particles: unknown material {pm!r}, allowed one of "
                                 f"{', '.join(names)}")
            if isinstance(self.materials[names.index(pm)].eos, Void):
                raise SceneError(f"particles: void ({pm!r}) cannot carry particles")
        if g.geometry == "axisymmetric" and g.y0 == 0.0 and not self.boundaries.bottom.reflective:
            raise SceneError("boundary bottom: must be 'axis' where the grid touches the axis")
        if self.particles.active and self.particles.method == "pic" and PIC_VOID not in names:
            # classical PIC moves whole particles, so it can leave a cell with nothing in it:
            # a void material of its own takes that volume (docs/method.md, "Sweep")
            object.__setattr__(self, "materials", self.materials + (Material(PIC_VOID, Void()),))

    def material_index(self, name: str) -> int:
        return [m.name for m in self.materials].index(name)

    @property
    def method(self) -> str:
        """The method that runs: the particle method of the declared particle materials, grid
        where there are none (what the checkpoint and summary.json record)."""
        return self.particles.method if self.particles.materials else "grid"


def with_method(scene: Scene, method: str) -> Scene:
    """The scene with its particle materials under `method` (grid, mpm, pic) in place of its
    own: `--method`, `mmpc.run(method=)`, `mmpc.run_case(method=)` and a restart."""
    _choice("method", method, METHODS)
    if method != "grid" and not scene.particles.materials:
        raise SceneError(f"--method {method}: case {scene.name!r} declares no particle "
                         "materials, allowed: grid")
    if method == scene.particles.method:
        return scene
    # (PIC's own void goes with PIC: the new scene gains it again if it is PIC)
    materials = tuple(m for m in scene.materials if m.name != PIC_VOID)
    return dataclasses.replace(scene, materials=materials, particles=dataclasses.replace(
        scene.particles, method=method))
