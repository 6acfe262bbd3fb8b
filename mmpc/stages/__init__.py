"""The step as a plan: a tuple of named stages chosen once from the scene (docs/method.md,
"The step as a plan"). `plan(scene)` is the one place that decides which stages run and in
which order; Solver.step runs them, `mmpc run --explain` prints them and summary.json's
`stages` times them under the same names. Every stage body is a function (solver, dt, first)
in the module of its kind: lagrange, remap, particles, band, history; the halos are refreshed
through boundaries.Halos, timed as `boundaries`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..scene import Scene, unsteady
from . import band, history, lagrange, particles, remap


@dataclass(frozen=True)
class Stage:
    name: str
    body: Callable  # body(solver, dt, first)


@dataclass(frozen=True)
class Plan:
    """dt: the first stage (EOS, viscosity and the stable dt at time n; it returns dt);
    lagrange: the stages before the remap; sweeps: per direction the remap's stages (x then y
    on even steps, y then x on odd ones); after: the stages that close the step."""
    dt: Stage
    lagrange: tuple
    sweeps: dict
    after: tuple
    swaps_velocity: bool  # the step's new node velocity becomes the state's (gas dynamics)
    halos: bool  # the stages refresh halos (timed as `boundaries`)

    def names(self):
        names = [self.dt.name] + [s.name for s in self.lagrange]
        for d in self.sweeps:
            names += [s.name for s in self.sweeps[d]]
        names += [s.name for s in self.after]
        return names + (["boundaries"] if self.halos else [])


def chain(*bodies):
    """One stage body that runs several in order."""
    bodies = [b for b in bodies if b is not None]

    def run(h, dt, first):
        for b in bodies:
            b(h, dt, first)
    return run


def compressive(scene: Scene) -> bool:
    """A frozen field that can change a cell's volume on the grid: not one uniform velocity,
    or in r-z a uniform one with a radial component (its face flux grows with the radius)."""
    vels = {r.velocity if not callable(r.velocity) else None for r in scene.regions}
    if len(vels) != 1 or None in vels:
        return True
    return scene.grid.geometry != "planar" and next(iter(vels))[1] != 0.0


def plan(scene: Scene, gas: bool) -> Plan:
    """The stages of this scene's steps (gas: Solver.resolve_effects' choice)."""
    if not scene.effects.remap:  # the moving mesh's step (mmpc/moving_mesh.py)
        return Plan(Stage("mesh_eos_viscosity_dt", lagrange.mesh_eos_viscosity_dt),
                    (Stage("mesh_predict", lagrange.mesh_predict),
                     Stage("mesh_forces", lagrange.mesh_forces),
                     Stage("mesh_move", lagrange.mesh_move),
                     Stage("mesh_energy", lagrange.mesh_energy)), {}, (), False, False)
    spec = scene.particles
    parts, hist = spec.active, spec.active and bool(spec.history)
    multi = len(scene.materials) > 1
    lagrangian = []  # [name, [bodies]]
    if gas:
        dt = Stage("eos_viscosity_dt", lagrange.eos_viscosity_dt)
        lagrangian += [["pdv_predict", [lagrange.pdv_predict]],
                       ["accelerate", [lagrange.accelerate]]]
        if parts:
            lagrangian.append(["particles_move", [particles.move]])
        lagrangian.append(["face_fluxes", [lagrange.face_fluxes]])
        lagrangian.append(["pdv_correct", ([lagrange.save_materials] if parts else [])
                           + [lagrange.pdv_correct]])
        if parts:
            lagrangian.append(["particles_thermo", [particles.thermo]])
        if hist:
            lagrangian.append(["particles_history", [history.update]])
        lagrangian[-1][1].append(lagrange.cell_halos)
    else:
        dt = Stage("advection_dt", lagrange.advection_dt)
        frozen_t = any(unsteady(r.velocity) for r in scene.regions)
        lagrangian.append(["face_fluxes", ([lagrange.frozen_velocity] if frozen_t else [])
                    + [lagrange.frozen_face_fluxes]])
        if parts:
            lagrangian.append(["particles_move", [particles.move]])
        if compressive(scene):
            lagrangian.append(["advect_compression", [lagrange.advect_compression]])
        if hist:
            lagrangian.append(["particles_history", [history.update]])
    adv = "particle_sweep" if parts else ("advect_materials" if multi else "advect_cells")
    open_sides = any(not b.reflective for b in scene.boundaries.sides())
    sweeps = {}
    for d in ("x", "y"):
        body = {"particle_sweep": {"x": particles.sweep_x, "y": particles.sweep_y},
                "advect_materials": {"x": remap.advect_materials_x, "y": remap.advect_materials_y},
                "advect_cells": {"x": remap.advect_cells_x, "y": remap.advect_cells_y}}[adv][d]
        book = {"x": remap.book_x, "y": remap.book_y}[d] if open_sides else None
        st = [[f"{adv}_{d}", [body, book, remap.cell_halos]]]
        if gas:
            st.append([f"advect_mom_{d}", [{"x": remap.advect_mom_x, "y": remap.advect_mom_y}[d]]])
            if scene.numerics.ke_fix:
                st.append(["ke_to_cells", [remap.ke_to_cells]])
            st[-1][1].append(remap.node_halos)
        sweeps[d] = tuple(Stage(n, chain(*b)) for n, b in st)
    after = []
    if parts:
        after.append(["particles_merge", [particles.merge]])
        if spec.coverage == "band":
            after.append(["particles_band", [band.update]])
        after[-1][1].append(particles.count)
    return Plan(dt, tuple(Stage(n, chain(*b)) for n, b in lagrangian), sweeps,
                tuple(Stage(n, chain(*b)) for n, b in after), gas, True)
