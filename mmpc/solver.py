"""One step of a scene: the plan of its stages (mmpc/stages), the run state and the workspace.

step = the plan: EOS, viscosity and dt -> PdV predictor -> accelerate -> face fluxes -> PdV
corrector -> two remap sweeps (x then y on even steps, y then x on odd ones), each cells ->
books -> halos -> momentum -> halos (docs/method.md, "The step as a plan").
"""
from __future__ import annotations

import time
import numpy as np

from . import stages
from .scene import Scene, SceneError, pressure, unsteady
from .stages import history, lagrange, particles
from .stages.boundaries import MATERIAL_FIELDS, SIDES, Halos, inflow_material
from .stages.workspace import Setup, Workspace
from .parallel import Domain
from .parallel import particles as pparticles
from .parallel.exchange import exchange
from .state import State

MAX_THREADS = 256


class StageTimer:
    """Calls and seconds per stage, for summary.json `stages`. Stages never nest (a halo
    refresh is a stage of its own), so each time is exclusive and they add up to the steps'."""

    def __init__(self):
        self.reset()

    def reset(self):
        """Forget what was timed (bench/grind.py: after its warm-up step)."""
        self.calls = {}
        self.seconds = {}

    def add(self, name, seconds):
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds
        self.calls[name] = self.calls.get(name, 0) + 1

    def report(self):
        return [{"name": n, "calls": self.calls[n], "seconds": round(self.seconds[n], 6)}
                for n in self.calls]


def resolve_effects(scene: Scene):
    """(gas_dynamics, reason): the scene's choice, or inferred. Gas dynamics can be left out
    exactly when nothing can ever make a force: every region at zero pressure with one uniform
    velocity, no viscosity source (uniform flow does not compress), and every side either open
    at zero pressure with that same velocity, or a wall the flow runs along."""
    if scene.effects.gas_dynamics is not None:
        return scene.effects.gas_dynamics, "set by the scene"
    eos = {m.name: m.eos for m in scene.materials}
    vels = {r.velocity if not callable(r.velocity) else None for r in scene.regions}
    if len(vels) != 1 or None in vels:
        return True, "inferred: the initial velocity is not uniform"
    u = vels.pop()
    if any(float(pressure(eos[r.material], r.rho, r.e)) != 0.0 for r in scene.regions):
        return True, "inferred: a region has non-zero pressure"
    for s, b in enumerate(scene.boundaries.sides()):
        normal = u[0] if s < 2 else u[1]
        if b.reflective and normal != 0.0:
            return True, f"inferred: the flow runs into the {SIDES[s]} wall"
        inflow_eos = scene.materials[inflow_material(scene, b)].eos
        if b.kind == "inflow" and (tuple(b.velocity) != tuple(u) or
                                   float(pressure(inflow_eos, b.rho, b.e)) != 0):
            return True, f"inferred: the {SIDES[s]} inflow drives the flow"
        if b.kind == "pressure" and b.pressure != 0.0:
            return True, f"inferred: the {SIDES[s]} side holds a pressure"
    return False, ("inferred: zero pressure everywhere and a uniform velocity that nothing "
                   "can change (pure advection)")


def check_threads(n) -> int:
    """Threads for the line-parallel sweeps: an integer in [1, MAX_THREADS]. Results do not
    depend on it (the lines are independent and particles made in a sweep are put in line
    order). One by default: the measured gain of a second thread is in docs/performance.md
    (bench/threads.py)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_THREADS:
        raise SceneError(f"threads: got {n!r}, allowed an integer in [1, {MAX_THREADS}]")
    return int(n)


class Solver:
    """The step of one scene: its plan (chosen once), the run state, the workspace.

    Solver(scene) starts from the painted (and seeded) initial state; Solver(scene, state=...,
    store=...) continues a given state (a checkpoint's: nothing painted or seeded). Under
    mpiexec (ranks = (px, py), either may be None: the decomposition, mmpc/parallel) each rank
    paints its own block; a given state is the whole grid's, of which each rank keeps its
    block. domain: the
    decomposition whose block (this rank's) the given state already is: a rank's checkpoint
    piece."""

    def __init__(self, scene: Scene, state: State | None = None, *, threads: int = 1,
                 store=None, ranks=None, domain: Domain | None = None):
        self.scene = scene
        self.threads = check_threads(threads)
        self.gas, self.gas_reason = resolve_effects(scene)
        self.plan = stages.plan(scene, self.gas)
        fresh = state is None
        if not fresh and scene.particles.active and store is None:
            raise SceneError("Solver: a given state with particles needs its particle store")
        if domain is not None and not fresh:
            self.domain, self.state = domain, state
        elif fresh:  # each rank paints its block (the whole grid with one process)
            self.domain = Domain(scene, ranks)
            self.state = State(scene, paint=False, geom=self.domain.geometry())
            self.state.paint(scene, self.domain)
        else:
            self.domain = Domain(scene, ranks)
            self.state = self.domain.local(state)
            if store is not None:
                store = pparticles.local(self.domain, store)
        s = self.state
        self.timer = StageTimer()
        self.halos = Halos(scene, self.domain)
        self.setup = Setup(scene, s.geom, self.gas)
        self.ws = Workspace(scene, self.setup, s.rho.shape, self.plan.needs(), self.threads)
        self.unsteady = any(unsteady(r.velocity) for r in scene.regions)
        self.advection_limit = None  # the frozen field's Courant limit (stages.lagrange)
        self.dt_control_last = None
        self._dt_at_step = None  # the step whose EOS / viscosity the dt stage made
        spec = scene.particles
        if spec.active:
            from .particles import ParticleStore
            from .seeding import seed
            self.part = store if store is not None else ParticleStore(
                history=spec.history, grid_shape=(len(scene.materials),) + s.rho.shape)
            if fresh:
                keys = seed(scene, s, self.part, self.setup.pmats, spec.ppc, spec.lattice,
                            spec.nmax)
                pparticles.number_seeded(self, keys)
                s.pband[self.domain.owned_cells()] = int(sum(1 << m for m in self.setup.pmats))
                if spec.history:
                    history.init(self)
                if spec.coverage == "band":
                    # (over MPI the band reads the neighbours' painted fractions beyond the
                    # block's edges, as one process reads them; the domain's own ghost layers
                    # are filled only below, for one process and N alike)
                    for axis in ("x", "y"):
                        exchange(self.domain.cart, self.domain.neighbours, list(s.vf),
                                 self.setup.cells, axis, False, s.geom.G)
                    stages.band.update(self)
                s.books.n_max = pparticles.total(self)
            self.sweep_grids = particles.sweep_grids(s, self.ws, self.setup, self.part)
        else:
            self.part = None
        if fresh:  # the painted state's halos
            mats = MATERIAL_FIELDS if self.setup.per_material else ()
            self.halos.fill_cells(s, ("rho", "e") + mats, self.setup.cells)
            self.halos.fill_nodes(s.ux, s.uy, self.setup.nodes)
        self.moving_mesh = None
        if not scene.effects.remap:
            from .moving_mesh import MovingMesh
            self.moving_mesh = MovingMesh(scene, s)
            self.moving_mesh.sync(s)

    @staticmethod
    def explain(scene: Scene):
        """The stages a run's steps run, in order, one line each as `mmpc run CASE --explain`
        prints them (a halo stage with the fields it refreshes); summary.json's `stages` times
        them under the same names (tests/test_plan.py compares the two for every case and
        method). The first stage chooses dt; the sweeps are printed x then y."""
        return [st.explain() for st in stages.plan(scene, resolve_effects(scene)[0]).stages()]

    @staticmethod
    def stage_names(scene: Scene):
        """The names of the stages of Solver.explain, in the same order."""
        return stages.plan(scene, resolve_effects(scene)[0]).names()

    def checkpoint(self):
        """Every array the next step reads: state | particle store | moved mesh; the whole
        grid's, on rank 0 (None on the other ranks: collective)."""
        whole = self.domain.gather(self.state)
        part = pparticles.gathered(self) if self.part is not None else None  # (collective)
        if whole is None:
            return None
        out = whole.checkpoint()
        if part is not None:
            out.update(part.arrays(), _next_id=np.int64(part.next_id))
        if self.moving_mesh is not None:
            out.update(self.moving_mesh.arrays())
        return out

    def piece(self):
        """This rank's part of a parallel run's checkpoint: its block's state (ghosts
        included) and its particles (their cells in the block's indices)."""
        out = self.state.checkpoint()
        if self.part is not None:
            out.update(self.part.arrays(), _next_id=np.int64(self.part.next_id))
        return out

    @classmethod
    def from_checkpoint(cls, scene: Scene, arrays, *, threads: int = 1, ranks=None,
                        piece: bool = False):
        """The run a checkpoint holds (State.checkpoint's schema), built without painting or
        seeding: the whole grid's, or (piece) this rank's block of a parallel run's checkpoint
        on the decomposition that wrote it."""
        domain = Domain(scene, ranks) if piece else None
        state = State.from_checkpoint(scene, arrays,
                                      geom=domain.geometry() if piece else None)
        store = None
        if scene.particles.active:
            from .particles import ParticleStore
            store = ParticleStore(history=scene.particles.history,
                                  grid_shape=(len(scene.materials),) + state.rho.shape)
            store.load({k: v for k, v in arrays.items() if k.startswith("p_")},
                       int(arrays["_next_id"]))
        h = cls(scene, state, threads=threads, store=store, ranks=ranks, domain=domain)
        if h.moving_mesh is not None:
            h.moving_mesh.load(arrays, state)
        return h

    # ------------------------------------------------------------------ the step
    def _run(self, stage, dt, first=False):
        t0 = time.perf_counter()
        out = stage.body(self, dt, first)
        self.timer.add(stage.name, time.perf_counter() - t0)
        return out

    def _stable_dt(self):
        """The plan's dt stages (the first returns the stable dt; then any others); the
        smallest of the ranks'."""
        dt = self.domain.global_dt(self, self._run(self.plan.dt[0], None))
        for st in self.plan.dt[1:]:
            self._run(st, None)
        return dt

    def step(self, dt):
        """Advance the state by dt: the plan's stages (the dt stages first if choose_dt has not
        run them for this state)."""
        s, plan = self.state, self.plan
        if s.step == 0:  # the masses the run starts from (as given: a test may set the state)
            s.books.mass0_m = s.material_masses(self.domain.cell_sum)
        if self._dt_at_step != s.step:
            self._stable_dt()
        for st in plan.lagrange:
            self._run(st, dt)
        if plan.sweeps:
            for j, d in enumerate(("x", "y") if s.step % 2 == 0 else ("y", "x")):
                for st in plan.sweeps[d]:
                    self._run(st, dt, j == 0)
        for st in plan.after:
            self._run(st, dt)
        if plan.swaps_velocity:
            s.ux, self.ws.ux1 = self.ws.ux1, s.ux
            s.uy, self.ws.uy1 = self.ws.uy1, s.uy
        s.t += dt
        s.step += 1
        s.dt_prev = dt
        self._dt_at_step = None

    def choose_dt(self, t_target):
        """The step's dt: the plan's dt stages (stability limit), growth limit, dt_max,
        landing on t_target."""
        c, num = self.scene.control, self.scene.numerics
        dt = self._stable_dt()
        self._dt_at_step = self.state.step
        if self.state.dt_prev > 0:
            dt = min(dt, num.dt_growth * self.state.dt_prev)
        else:
            dt = min(dt, c.dt_init if c.dt_init is not None else 0.1 * dt)
        if c.dt_max is not None:
            dt = min(dt, c.dt_max)
        remaining = t_target - self.state.t
        if dt >= remaining:
            dt = remaining
        elif dt > 0.5 * remaining:
            dt = 0.5 * remaining  # no sliver step before an output time
        return dt

    def stable_dt(self):
        """EOS, viscosity and the stable dt at time n (the gas dynamics' dt stage, untimed)."""
        return lagrange.eos_viscosity_dt(self)

    @property
    def dt_control(self):
        """What limited the last stable time step, as CloverLeaf reports it: (control, k, i),
        control "sound", "velocity" or "divergence" (_lagrange.DtControl) in cell (k, i)
        (ghost-layer indices; on a Lagrangian mesh its own, no ghosts); None before the first
        step or without gas dynamics. The step's dt may be smaller still (the growth limit,
        dt_max, an output time: choose_dt)."""
        return self.moving_mesh.dt_control if self.moving_mesh is not None else self.dt_control_last

    # ------------------------------------- read-only views of the run state and the setup
    ie_out = property(lambda self: self.state.books.ie_out)
    mass_out_m = property(lambda self: self.state.books.mass_out_m)
    ke_floor_added = property(lambda self: self.state.books.ke_floor_added)
    n_max = property(lambda self: self.state.books.n_max)
    pband = property(lambda self: self.state.pband)
    pmats = property(lambda self: self.setup.pmats)
