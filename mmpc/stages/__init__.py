"""The step as a plan: a tuple of named stages chosen once from the scene (docs/method.md,
"The step as a plan"). `plan(scene)` is the one place that decides which stages run, in which
order, which scratch arrays each one needs (stages/workspace.py) and which fields each halo
stage refreshes; Solver.step runs them, `mmpc run --explain` prints them and summary.json's
`stages` times each under its name, exclusively. Every stage body is a function (solver, dt,
first) in the module of its kind: lagrange, remap, particles, band, history, boundaries (the
halo refreshes)."""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Callable

from ..scene import Scene, unsteady
from . import band, boundaries, history, lagrange, particles, remap
from .workspace import per_material


@dataclass(frozen=True)
class Stage:
    """name: as --explain prints it and summary.json times it; body(solver, dt, first);
    needs: the workspace groups the body reads or writes (stages/workspace.py SCRATCH);
    fields: of a halo stage, the fields whose ghost layers it refreshes."""
    name: str
    body: Callable
    needs: tuple = ()
    fields: tuple = ()

    def explain(self) -> str:
        """The stage's line in `mmpc run --explain`."""
        return f"{self.name}: {', '.join(self.fields)}" if self.fields else self.name


NEW_VELOCITY = "velocity_new"  # the workspace group of ux1, uy1


def halo(name, cells=(), velocity=None, faces=()):
    """A halo stage: the state's cell fields named (per material: vf, rho_m, e_m of every
    material), a node velocity (velocity: "state", the state's ux, uy, or "new", the step's
    ux1, uy1 in the workspace) and a sweep's face arrays ((name, axis) pairs), refreshed
    together: one message to each neighbour along each axis (boundaries.Halos.refresh)."""
    vel = {None: (), "state": ("ux", "uy"), "new": ("ux1", "uy1")}[velocity]
    needs = (((NEW_VELOCITY,) if velocity == "new" else ())
             + (("face_fluxes",) if faces else ()))
    return Stage(name, partial(boundaries.refresh, cells=cells, velocity=velocity,
                               faces=faces), needs, tuple(f for f, _ in faces) + cells + vel)


def halo_cells(name, fields):
    """A halo stage of cell fields."""
    return halo(name, cells=fields)


def halo_nodes(name, new: bool):
    """A halo stage of a node velocity: the state's (ux, uy) or, new, the step's new one (ux1,
    uy1, in the workspace)."""
    return halo(name, velocity="new" if new else "state")


def halo_particles(d):
    """A halo stage of the particles before the sweep along d: copies of the neighbours'
    particles in their cells next to the block's edges along d, whose boxes the edge faces
    split (parallel.particles; one process: nothing to do)."""
    return Stage(f"halo_particles_{d}", partial(particles.ghost_copies, axis=d), (),
                 ("particles",))


@dataclass(frozen=True)
class Plan:
    """dt: the stages that make the stable dt at time n (the first returns it; with gas
    dynamics it makes EOS and viscosity, whose halos follow the predictor); lagrange: the
    stages before the remap; sweeps: per direction the remap's stages (x then y on even steps,
    y then x on odd ones); after: the stages that close the step."""
    dt: tuple
    lagrange: tuple
    sweeps: dict
    after: tuple
    swaps_velocity: bool  # the step's new node velocity becomes the state's (gas dynamics)

    def stages(self):
        """Every stage in the order --explain prints them (the sweeps x then y)."""
        return (list(self.dt) + list(self.lagrange)
                + [s for d in self.sweeps for s in self.sweeps[d]] + list(self.after))

    def names(self):
        return [s.name for s in self.stages()]

    def needs(self):
        """The workspace groups the stages declare (stages/workspace.py)."""
        return {n for s in self.stages() for n in s.needs}


def compressive(scene: Scene) -> bool:
    """A frozen field that can change a cell's volume on the grid: not one uniform velocity,
    or in r-z a uniform one with a radial component (its face flux grows with the radius)."""
    vels = {r.velocity if not callable(r.velocity) else None for r in scene.regions}
    if len(vels) != 1 or None in vels:
        return True
    return scene.grid.geometry != "planar" and next(iter(vels))[1] != 0.0


# the bodies of a sweep's stages, per direction
SWEEP_BODIES = {
    "x": dict(particles=particles.sweep_x, materials=remap.advect_materials_x,
              cells=remap.advect_cells_x, book=remap.book_x, momentum=remap.advect_mom_x),
    "y": dict(particles=particles.sweep_y, materials=remap.advect_materials_y,
              cells=remap.advect_cells_y, book=remap.book_y, momentum=remap.advect_mom_y),
}


def plan(scene: Scene, gas: bool) -> Plan:
    """The stages of this scene's steps (gas: Solver.resolve_effects' choice)."""
    if not scene.effects.remap:  # the moving mesh's step (mmpc/moving_mesh.py)
        return Plan((Stage("mesh_eos_viscosity_dt", lagrange.mesh_eos_viscosity_dt),),
                    (Stage("mesh_predict", lagrange.mesh_predict),
                     Stage("mesh_forces", lagrange.mesh_forces),
                     Stage("mesh_move", lagrange.mesh_move),
                     Stage("mesh_energy", lagrange.mesh_energy)), {}, (), False)
    spec = scene.particles
    parts, hist = spec.active, spec.active and bool(spec.history)
    multi = per_material(scene)
    mats = ("vf", "rho_m", "e_m") if multi else ()  # with one material: views of rho, e
    eos_mm = ("material_eos",) if multi else ()
    cells = halo_cells("halo_cells", ("rho", "e") + mats)
    new_nodes = halo_nodes("halo_nodes", new=True)
    pwork = ("particle_work",) if parts else ()
    lag = []
    if gas:
        # (the predictor reads its own cell's p and q alone: one halo after it for both)
        dt = (Stage("eos_viscosity_dt", lagrange.eos_viscosity_dt, eos_mm),)
        lag += [Stage("pdv_predict", lagrange.pdv_predict, eos_mm),
                halo_cells("halo_p_q", ("p", "q")),
                Stage("accelerate", lagrange.accelerate, (NEW_VELOCITY,)),
                new_nodes]
        if parts:
            lag.append(Stage("particles_move", particles.move, pwork + (NEW_VELOCITY,)))
        lag.append(Stage("face_fluxes", lagrange.face_fluxes, ("face_fluxes", NEW_VELOCITY)))
        if parts:
            lag.append(Stage("save_materials", lagrange.save_materials, ("thermo_reference",)))
        lag.append(Stage("pdv_correct", lagrange.pdv_correct, ("face_fluxes",) + eos_mm))
        if parts:
            lag.append(Stage("particles_thermo", particles.thermo,
                             ("thermo_reference", "face_fluxes")))
        if hist:
            lag.append(Stage("particles_history", history.update))
        lag.append(cells)
    else:
        dt = (Stage("advection_dt", lagrange.advection_dt),)
        if any(unsteady(r.velocity) for r in scene.regions):
            lag += [Stage("frozen_velocity", lagrange.frozen_velocity),
                    halo_nodes("halo_nodes", new=False)]
        lag.append(Stage("face_fluxes", lagrange.frozen_face_fluxes, ("face_fluxes",)))
        if parts:
            lag.append(Stage("particles_move", particles.move, pwork))
        if compressive(scene):
            lag += [Stage("advect_compression", lagrange.advect_compression, ("face_fluxes",)),
                    halo_cells("halo_rho", ("rho",) + (("rho_m",) if multi else ()))]
        if hist:
            lag.append(Stage("particles_history", history.update))
    open_sides = any(not b.reflective for b in scene.boundaries.sides())
    book_needs = (("face_fluxes",) + (("material_fluxes",) if multi else ()) + pwork)
    sweeps = {}
    for d, body in SWEEP_BODIES.items():
        if parts:
            adv = Stage(f"particle_sweep_{d}", body["particles"],
                        ("face_fluxes", "material_fluxes") + pwork)
        elif multi:
            adv = Stage(f"advect_materials_{d}", body["materials"], ("material_sweep",))
        else:
            adv = Stage(f"advect_cells_{d}", body["cells"], ("face_fluxes",))
        st = [halo_particles(d), adv] if parts else [adv]
        if gas:  # the momentum remap of the edge nodes reads two faces past a block's edge
            st.append(halo(f"halo_sweep_{d}", cells=cells.fields, faces=(("mf" + d, d),)))
        if open_sides:  # (the books read the domain's side faces alone)
            st.append(Stage(f"book_{d}", body["book"], book_needs))
        if gas:
            st.append(Stage(f"advect_mom_{d}", body["momentum"],
                            ("momentum", NEW_VELOCITY, "face_fluxes")))
            if scene.numerics.ke_fix:
                st += [Stage("ke_to_cells", remap.ke_to_cells, ("momentum",)),
                       halo("halo_e_nodes", cells=("e",) + (("e_m",) if multi else ()),
                            velocity="new")]
            else:
                st.append(new_nodes)
        else:
            st.append(cells)
        sweeps[d] = tuple(st)
    after = []
    if parts:
        after.append(Stage("particles_merge", particles.merge, pwork))
        if spec.coverage == "band":
            after.append(Stage("particles_band", band.update))
        after.append(Stage("particles_count", particles.count))
    return Plan(dt, tuple(lag), sweeps, tuple(after), gas)
