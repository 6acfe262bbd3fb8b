"""What a step needs besides the run state: the scene's constants as the kernels take them
(Setup) and the named scratch arrays (Workspace). Both are made once from the scene and the
plan; a scratch array exists exactly when a stage of the plan uses it."""
from __future__ import annotations

import numpy as np

from .. import _lagrange, _multi, _particles, _remap
from ..history import codes as history_codes
from ..scene import PIC_VOID, Scene, Void
from ..state import G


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
        self.multi = self.nmat > 1 or spec.active
        self.axes = _lagrange.GridAxes(geom.dxc, geom.dyc, geom.rc, geom.ry)
        self.eos = np.array(scene.materials[0].eos.params(), float)
        self.eosp = material_eos(scene)
        self.dt_params = dict(q_quad=num.q_quad, q_lin=num.q_lin, cfl=scene.control.cfl,
                              dvol_max=num.dvol_max, viscosity=scene.effects.viscosity)
        self.order = num.remap_order
        self.ke_fix = num.ke_fix
        # the kinetic-energy return's floor (e never taken below 0 by it) applies to ideal
        # gases (a three-term material's e may be negative)
        self.ke_floor_m = np.array([num.ke_floor and type(m.eos).__name__ == "IdealGas"
                                    for m in scene.materials], np.int32)
        self.open_sides = [s for s, b in enumerate(scene.boundaries.sides()) if not b.reflective]
        # index ranges [k0, k1) x [i0, i1) of the cells and nodes this process updates
        ny, nx = geom.ny, geom.nx
        self.cells = (G, G + ny, G, G + nx)
        self.nodes = (G, G + ny + 1, G, G + nx + 1)
        # the lines a sweep advects (rows for x, columns for y), one ghost line each side
        self.lines = {"x": (G - 1, G + ny + 1), "y": (G - 1, G + nx + 1)}
        # the single-material remap's sweep directions in their line frames (y: transposed);
        # cell volumes (dxc dyc) rc in this order, as the sweeps have always rounded them
        vol = geom.dxc[None, :] * geom.dyc[:, None] * geom.rc[:, None]
        k0, k1, i0, i1 = self.nodes
        self.sweeps = {"x": _remap.Direction(vol, geom.dxc, self.lines["x"], self.nodes),
                       "y": _remap.Direction(vol.T, geom.dyc, self.lines["y"], (i0, i1, k0, k1))}
        if spec.active:
            self.pmats = [scene.material_index(n) for n in spec.materials]
            self.is_pmat = np.zeros(self.nmat, np.int32)
            self.is_pmat[self.pmats] = 1
            self.method_code = int({"mpm": _particles.Method.MPM,
                                    "pic": _particles.Method.PIC}[spec.method])
            self.hist_codes, self.hist_max = history_codes(spec.history)
            # PIC's void: the holes its whole particles leave (the scene adds it)
            names = [m.name for m in scene.materials]
            self.void_m = names.index(PIC_VOID) if spec.method == "pic" else -1
            k, pref, m = spec.burn  # burn_fraction's rate constants, as the history kernels take
            self.burn = dict(k=k, pref=pref, m=m)


class Workspace:
    """Named scratch arrays of the step (nothing in them outlives a step)."""

    def __init__(self, scene: Scene, setup: Setup, shape, names, threads: int):
        NY, NX = shape
        nm = setup.nmat
        z = np.zeros
        names = set(names)
        if "face_fluxes" in names:  # face volume, mass and energy fluxes
            self.vfx, self.mfx, self.efx = (z((NY, NX + 1)) for _ in range(3))
            self.vfy, self.mfy, self.efy = (z((NY + 1, NX)) for _ in range(3))
        if "accelerate" in names:  # the node velocity at n+1 (swapped into the state)
            self.ux1, self.uy1 = z((NY + 1, NX + 1)), z((NY + 1, NX + 1))
        if "advect_mom_x" in names:  # momentum remap: its work (a line in x, planes in y)
            self.mom = _remap.MomentumWork(max(NY, NX) + 1)
            self.dk = z((NY + 1, NX + 1))  # kinetic energy the remap lost, per node mass
        if setup.multi:
            self.pm = z((nm, NY, NX))  # per-material pressure
            self.eos_mm = _multi.MaterialEOS(setup.eosp, self.pm)  # the multi-material PdV's
            self.fx = [z((nm, NY, NX + 1)) for _ in range(3)]  # material volume, mass, energy
            self.fy = [z((nm, NY + 1, NX)) for _ in range(3)]
        if "advect_materials_x" in names:  # the multi-material sweeps' face arrays and work
            T = lambda a: a.swapaxes(-1, -2)
            self.mm_faces = {
                "x": _multi.SweepFaces(self.vfx, self.vfy, self.mfx, self.efx, *self.fx),
                "y": _multi.SweepFaces(self.vfy.T, self.vfx.T, self.mfy.T, self.efy.T,
                                       *map(T, self.fy))}
            self.mm_work = _multi.SweepWork(threads, nm, shape)
        if scene.particles.active:
            nh = len(scene.particles.history)
            self.pwork = _particles.ParticleWork(threads, nm, (NY, NX))  # per thread and cell
            self.has_p = z((NY, NX), np.int32)
            self.psum = [z((nm, NY, NX)) for _ in range(3)]  # volume, mass, energy
            self.pgone = z((nm, NY, NX), np.int32)
            self.pratio = z((nm, NY, NX))
            self.pfx = z((nm, NY, NX + 1))
            self.pfy = z((nm, NY + 1, NX))
            self.hfx = z((nh, nm, NY, NX + 1))
            self.hfy = z((nh, nm, NY + 1, NX))
            self.hp = z((nh, nm, NY, NX))
        if "particles_thermo" in names:  # each material's cell state before the corrector
            self.vf0, self.rho0, self.e0 = (z((nm, NY, NX)) for _ in range(3))
