"""What a step needs besides the run state: the scene's constants as the kernels take them
(Setup) and the named scratch arrays (Workspace). Both are made once from the scene and the
plan; a scratch group exists exactly when a stage of the plan declares it (Stage.needs)."""
from __future__ import annotations

import numpy as np

from .. import _lagrange, _multi, _particles, _remap
from ..scene import PIC_VOID, IdealGas, Scene, Void
from .history import kernel_codes


def per_material(scene: Scene) -> bool:
    """The cells are updated material by material (the _multi kernels, their own vf, rho_m,
    e_m): several materials, or particles (their formulas read each material's change)."""
    return len(scene.materials) > 1 or scene.particles.active


def material_eos(scene: Scene):
    """Per material its EOS parameters and a last column 1 for void (the multi-material kernels)."""
    return np.array([m.eos.params() + (1.0 if isinstance(m.eos, Void) else 0.0,)
                     for m in scene.materials])


class Setup:
    """The scene's constants for the stages: EOS parameters, the dt controls, the particle
    method's codes, the index ranges of the cells and nodes a stage updates."""

    def __init__(self, scene: Scene, geom, gas: bool):
        num, spec = scene.numerics, scene.particles
        self.gas = gas
        self.nmat = len(scene.materials)
        self.per_material = per_material(scene)  # the _multi kernels (stages.per_material)
        self.axes = _lagrange.GridAxes(geom.dxc, geom.dyc, geom.rc, geom.ry)
        self.eos = np.array(scene.materials[0].eos.params(), float)
        self.eosp = material_eos(scene)
        self.dt_params = dict(q_quad=num.q_quad, q_lin=num.q_lin, cfl=scene.control.cfl,
                              dvol_max=num.dvol_max, viscosity=scene.effects.viscosity)
        self.order = num.remap_order
        self.ke_fix = num.ke_fix
        # the kinetic-energy return's floor (e never taken below 0 by it) applies to ideal
        # gases (a three-term material's e may be negative)
        self.ke_floor_m = np.array([num.ke_floor and isinstance(m.eos, IdealGas)
                                    for m in scene.materials], np.int32)
        self.open_sides = [s for s, b in enumerate(scene.boundaries.sides()) if not b.reflective]
        # index ranges [k0, k1) x [i0, i1) of the cells and nodes this process updates
        ny, nx, G = geom.ny, geom.nx, geom.G
        self.cells = (G, G + ny, G, G + nx)
        self.nodes = (G, G + ny + 1, G, G + nx + 1)
        # the lines a sweep advects (rows for x, columns for y), one ghost line each side
        self.lines = {"x": (G - 1, G + ny + 1), "y": (G - 1, G + nx + 1)}
        # the single-material remap's sweep directions in their line frames (y: transposed);
        # cell volumes (dxc dyc) rc in this order, as the sweeps have always rounded them
        vol = geom.dxc[None, :] * geom.dyc[:, None] * geom.rc[:, None]
        k0, k1, i0, i1 = self.nodes
        self.directions = {"x": _remap.Direction(vol, geom.dxc, self.lines["x"], self.nodes),
                           "y": _remap.Direction(vol.T, geom.dyc, self.lines["y"], (i0, i1, k0, k1))}
        if spec.active:
            self.pmats = [scene.material_index(n) for n in spec.materials]
            self.is_pmat = np.zeros(self.nmat, np.int32)
            self.is_pmat[self.pmats] = 1
            self.method_code = int({"mpm": _particles.Method.MPM,
                                    "pic": _particles.Method.PIC}[spec.method])
            self.hist_codes, self.hist_max = kernel_codes(spec.history)
            # PIC's void: the holes its whole particles leave (the scene adds it)
            names = [m.name for m in scene.materials]
            self.void_m = names.index(PIC_VOID) if spec.method == "pic" else -1
            k, pref, m = spec.burn  # burn_fraction's rate constants, as the history kernels take
            self.burn = dict(k=k, pref=pref, m=m)


class Scratch:
    """A group of the step's scratch arrays: make(ws, scene, setup, shape, threads) sets them
    on the workspace; after: the groups it is built on (made first)."""

    def __init__(self, make, after=()):
        self.make = make
        self.after = after


def _face_fluxes(ws, scene, setup, shape, threads):
    """Face volume, mass and energy fluxes."""
    NY, NX = shape
    ws.vfx, ws.mfx, ws.efx = (np.zeros((NY, NX + 1)) for _ in range(3))
    ws.vfy, ws.mfy, ws.efy = (np.zeros((NY + 1, NX)) for _ in range(3))


def _velocity_new(ws, scene, setup, shape, threads):
    """The node velocity at n+1 (swapped into the state at the step's end)."""
    NY, NX = shape
    ws.ux1, ws.uy1 = np.zeros((NY + 1, NX + 1)), np.zeros((NY + 1, NX + 1))


def _momentum(ws, scene, setup, shape, threads):
    """The momentum remap's work (a line per thread in x; in y, the last few positions of every
    line) and the kinetic energy it lost per node mass."""
    NY, NX = shape
    ws.mom = _remap.MomentumWork(max(NY, NX) + 1, threads)
    ws.dk = np.zeros((NY + 1, NX + 1))
    ws.ke_rows = np.zeros(NY)  # ke_to_cells: the floor's energy per row


def _material_eos(ws, scene, setup, shape, threads):
    """Per-material pressure and the multi-material PdV's EOS holder."""
    ws.pm = np.zeros((setup.nmat,) + tuple(shape))
    ws.eos_mm = _multi.MaterialEOS(setup.eosp, ws.pm)


def _material_fluxes(ws, scene, setup, shape, threads):
    """Per material the volume, mass and energy through the x and the y faces."""
    NY, NX = shape
    ws.fx = [np.zeros((setup.nmat, NY, NX + 1)) for _ in range(3)]
    ws.fy = [np.zeros((setup.nmat, NY + 1, NX)) for _ in range(3)]


def _material_sweep(ws, scene, setup, shape, threads):
    """The multi-material sweeps' face arrays per direction (y: transposed views) and work."""
    T = lambda a: a.swapaxes(-1, -2)
    ws.mm_faces = {
        "x": _multi.SweepFaces(ws.vfx, ws.vfy, ws.mfx, ws.efx, *ws.fx),
        "y": _multi.SweepFaces(ws.vfy.T, ws.vfx.T, ws.mfy.T, ws.efy.T, *map(T, ws.fy))}
    ws.mm_work = _multi.SweepWork(threads, setup.nmat, shape)


def _particle_work(ws, scene, setup, shape, threads):
    """The particle kernels' work per thread and cell; the sweep's particle sums per material
    and cell, the particles' mass through the faces, their history fluxes."""
    NY, NX = shape
    nm, nh = setup.nmat, len(scene.particles.history)
    z = np.zeros
    ws.pwork = _particles.ParticleWork(threads, nm, (NY, NX))
    ws.has_p = z((NY, NX), np.int32)
    ws.psum = [z((nm, NY, NX)) for _ in range(3)]  # volume, mass, energy
    ws.pgone = z((nm, NY, NX), np.int32)
    ws.pratio = z((nm, NY, NX))
    ws.pfx = z((nm, NY, NX + 1))
    ws.pfy = z((nm, NY + 1, NX))
    ws.hfx = z((nh, nm, NY, NX + 1))
    ws.hfy = z((nh, nm, NY + 1, NX))
    ws.hp = z((nh, nm, NY, NX))


def _thermo_reference(ws, scene, setup, shape, threads):
    """Each material's cell state before the PdV corrector (the particles' formulas read the
    change)."""
    ws.vf0, ws.rho0, ws.e0 = (np.zeros((setup.nmat,) + tuple(shape)) for _ in range(3))


# Every scratch group, in the order they are made. A stage declares the groups it uses
# (stages.Stage.needs); the workspace holds exactly those and the ones they are built on.
SCRATCH = {
    "face_fluxes": Scratch(_face_fluxes),
    "velocity_new": Scratch(_velocity_new),
    "momentum": Scratch(_momentum),
    "material_eos": Scratch(_material_eos),
    "material_fluxes": Scratch(_material_fluxes),
    "material_sweep": Scratch(_material_sweep, after=("face_fluxes", "material_fluxes")),
    "particle_work": Scratch(_particle_work),
    "thermo_reference": Scratch(_thermo_reference),
}


def closure(groups):
    """The groups and those they are built on, in SCRATCH's order."""
    want = set()

    def add(g):
        if g not in SCRATCH:
            raise KeyError(f"workspace: no scratch group {g!r}, allowed one of "
                           f"{', '.join(SCRATCH)}")
        want.add(g)
        for a in SCRATCH[g].after:
            add(a)
    for g in groups:
        add(g)
    return [g for g in SCRATCH if g in want]


class Workspace:
    """Named scratch arrays of the step (nothing in them outlives a step): the groups the
    plan's stages declare (Plan.needs). groups: each group's attribute names."""

    def __init__(self, scene: Scene, setup: Setup, shape, needs, threads: int):
        self.groups = {}
        for g in closure(needs):
            before = set(vars(self))
            SCRATCH[g].make(self, scene, setup, tuple(shape), threads)
            self.groups[g] = tuple(sorted(set(vars(self)) - before))
