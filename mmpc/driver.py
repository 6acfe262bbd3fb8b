"""One step and a whole run: stage calls in order, no physics (the kernels hold it).

step = time step -> PdV predictor -> accelerate -> face fluxes -> PdV corrector -> two remap
sweeps (x then y on even steps, y then x on odd ones), each cells -> boundaries -> momentum.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager

import numpy as np

from . import _halo, _lagrange, _multi, _particles, _plagrange, _pmerge, _remap
from .history import codes as history_codes
from .scene import Scene, SceneError, Void, pressure, unsteady
from .state import G, State, cell_pressure, node_velocity

SIDES = ("left", "right", "bottom", "top")
UNSTEADY_SAMPLES = 101  # times at which a time-dependent frozen field's Courant limit is taken


class StageTimer:
    """Calls and seconds per stage, for summary.json `stages`."""

    def __init__(self):
        self.calls = {}
        self.seconds = {}
        self.on = True

    @contextmanager
    def __call__(self, name):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            if self.on:
                self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
                self.calls[name] = self.calls.get(name, 0) + 1

    @contextmanager
    def paused(self):
        """Nothing recorded inside (the set-up's calls of stage bodies)."""
        self.on = False
        try:
            yield
        finally:
            self.on = True

    def report(self):
        return [{"name": n, "calls": self.calls[n], "seconds": round(self.seconds[n], 6)}
                for n in self.calls]


def _inflow_material(scene: Scene, b):
    return scene.material_index(b.material) if b.material is not None else 0


def _halo_modes(scene: Scene):
    """Per field, the (modes, values) of the four sides for the halo kernels (_halo.CellMode,
    NodeMode); per material m the fields vf, rho_m, e_m are keyed (name, m)."""
    nm = len(scene.materials)
    fields = ["rho", "e", "p", "q"] + [(f, m) for m in range(nm) for f in ("vf", "rho_m", "e_m")]
    cell = {f: (np.zeros(4, np.int32), np.zeros(4)) for f in fields}
    node = {c: (np.zeros(4, np.int32), np.zeros(4)) for c in ("ux", "uy")}
    for s, b in enumerate(scene.boundaries.sides()):
        normal = "ux" if s < 2 else "uy"
        tangent = "uy" if s < 2 else "ux"
        if b.reflective:
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_MIRROR
            node[normal][0][s] = _halo.NodeMode.NODE_ODD
            node[tangent][0][s] = _halo.NodeMode.NODE_EVEN
        elif b.kind == "inflow":
            mi = _inflow_material(scene, b)
            eos = scene.materials[mi].eos
            vals = dict(rho=b.rho, e=b.e, p=float(pressure(eos, b.rho, b.e)), q=0.0)
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_FIXED
                if isinstance(f, tuple):
                    name, m = f
                    cell[f][1][s] = {"vf": 1.0, "rho_m": b.rho, "e_m": b.e}[name] if m == mi else 0.0
                else:
                    cell[f][1][s] = vals[f]
            for j, c in enumerate(("ux", "uy")):
                node[c][0][s] = _halo.NodeMode.NODE_FIXED
                node[c][1][s] = b.velocity[j]
        else:  # outflow, pressure: zero gradient; a pressure side holds p and no viscosity
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_COPY
            if b.kind == "pressure":
                cell["p"][0][s] = _halo.CellMode.CELL_FIXED
                cell["p"][1][s] = b.pressure
                cell["q"][0][s] = _halo.CellMode.CELL_FIXED
            for c in node:
                node[c][0][s] = _halo.NodeMode.NODE_COPY
    return cell, node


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
        inflow_eos = scene.materials[_inflow_material(scene, b)].eos
        if b.kind == "inflow" and (tuple(b.velocity) != tuple(u) or
                                   float(pressure(inflow_eos, b.rho, b.e)) != 0):
            return True, f"inferred: the {SIDES[s]} inflow drives the flow"
        if b.kind == "pressure" and b.pressure != 0.0:
            return True, f"inferred: the {SIDES[s]} side holds a pressure"
    return False, ("inferred: zero pressure everywhere and a uniform velocity that nothing "
                   "can change (pure advection)")


MAX_THREADS = 256


def threads() -> int:
    """Threads for the line-parallel sweeps: MMPC_THREADS (`mmpc run --threads N`), else 1.
    Results do not depend on it (the lines are independent and particles made in a sweep are
    put in line order). One by default: on this 2-core machine two threads made grid-only runs
    1.2-1.4x faster but particle runs 0.85-1.04x (bench/threads.py)."""
    n = os.environ.get("MMPC_THREADS", "").strip()
    if not n:
        return 1
    if not n.isdigit() or not 1 <= int(n) <= MAX_THREADS:
        raise SceneError(f"MMPC_THREADS: got {n!r}, allowed an integer in [1, {MAX_THREADS}]")
    return int(n)


class Hydro:
    """The grid hydro of one scene: state, boundary set-up and the step."""

    def __init__(self, scene: Scene, state: State | None = None):
        self.scene = scene
        self.state = state if state is not None else State(scene)
        self.timer = StageTimer()
        self.threads = threads()
        self.cell_halo, self.node_halo = _halo_modes(scene)
        g = self.state.geom
        self.axes = _lagrange.GridAxes(g.dxc, g.dyc, g.rc, g.ry)
        self.eos = np.array(scene.materials[0].eos.params(), float)
        num = scene.numerics
        self.dt_params = dict(q_quad=num.q_quad, q_lin=num.q_lin, cfl=scene.control.cfl,
                              dvol_max=num.dvol_max, viscosity=scene.effects.viscosity)
        self._dt_control = None
        po = scene.particles
        self.part = None
        if po.active:
            from .particles import ParticleStore, seed
            NY, NX = self.state.rho.shape
            nm = len(scene.materials)
            self.part = ParticleStore(history=po.history, grid_shape=(nm, NY, NX))
            self.pmats = [scene.material_index(n) for n in po.materials]
            seed(scene, self.state, self.part, self.pmats, po.ppc, po.lattice, po.nmax)
            self.is_pmat = np.zeros(len(scene.materials), np.int32)
            self.is_pmat[self.pmats] = 1
            self.ones_x = np.ones_like(self.state.geom.xc)  # the y sweep's odiv
            self.method_code = int({"mpm": _particles.Method.MPM, "pic": _particles.Method.PIC}[po.method])
            # the particle kernels' scratch (per thread, per cell, grown with the capacity)
            self.pwork = _particles.ParticleWork(self.threads, nm, (NY, NX))
            self.has_p = np.zeros((NY, NX), np.int32)
            self.psum = [np.zeros((nm, NY, NX)) for _ in range(3)]  # volume, mass, energy
            self.pgone = np.zeros((nm, NY, NX), np.int32)
            self.pratio = np.zeros((nm, NY, NX))
            self._sweep_grids = None
            self.pfx = np.zeros((nm, NY, NX + 1))
            self.pfy = np.zeros((nm, NY + 1, NX))
            # bit m of pband: material m lives on particles in that cell this step
            self.pband = np.zeros((NY, NX), np.int32)
            allbits = int(sum(1 << m for m in self.pmats))
            self.pband[self.state.geom.interior] = allbits  # ghosts: 0 (never particles)
            self.hist_codes, self.hist_max = history_codes(po.history)
            nh = len(po.history)
            self.hfx = np.zeros((nh, nm, NY, NX + 1))
            self.hfy = np.zeros((nh, nm, NY + 1, NX))
            self.hp = np.zeros((nh, nm, NY, NX))
            if nh:
                self.init_history()
            if po.coverage == "band":
                self.update_band()
            self.n_max = self.part.n
        self.multi = len(scene.materials) > 1 or self.part is not None
        if self.multi:
            s = self.state
            self.eosp = self.eosp_all()
            self.pm = np.zeros_like(s.vf)
            self.dvm = np.zeros(len(scene.materials))
            # per-thread work of the line-parallel sweeps (one row a block of lines; rows of
            # at least 128 bytes, so that two threads never write one cache line)
            self.avail_t = np.zeros((self.threads, max(16, len(scene.materials))))
            self.cls_t = np.zeros((self.threads, max(32, len(scene.materials))), np.int32)
            self.prev = np.zeros((3, len(scene.materials), max(s.rho.shape)))  # per line
            NY, NX = s.rho.shape
            nm = len(scene.materials)
            self.fx = [np.zeros((nm, NY, NX + 1)) for _ in range(3)]  # material volume, mass, energy
            self.fy = [np.zeros((nm, NY + 1, NX)) for _ in range(3)]
        self.mat_fields = [(f, m) for m in range(len(scene.materials))
                           for f in ("vf", "rho_m", "e_m")] if self.multi else []
        self.mass_out_m = np.zeros((len(scene.materials), 4))
        self.open_sides = [s for s, b in enumerate(scene.boundaries.sides()) if not b.reflective]
        self.gas, self.gas_reason = resolve_effects(scene)
        self._advection_dt = None  # the frozen field's Courant limit (advection_dt)
        self.unsteady = any(unsteady(r.velocity) for r in scene.regions)
        # mass and internal energy that left through each side (positive = out)
        self.mass_out = np.zeros(4)
        self.ie_out = np.zeros(4)
        # energy the kinetic-energy return's floor added (e never taken below 0 by it) and the
        # materials it applies to: ideal gases (a three-term material's e may be negative)
        self.ke_floor_added = 0.0
        self.ke_floor_m = np.array([scene.numerics.ke_floor and type(m.eos).__name__ == "IdealGas"
                                    for m in scene.materials], np.int32)
        with self.timer.paused():  # set-up, not a stage of the steps
            self.halo_cells("rho", "e", *self.mat_fields)
            self.halo_nodes(self.state.ux, self.state.uy)
        self.lag = None
        if not scene.effects.remap:
            from .lagrangian import LagrangeMesh
            self.lag = LagrangeMesh(scene, self.state)
            self.lag.sync(self.state)

    @staticmethod
    def stage_names(scene: Scene):
        """The stages a run's steps run, in order (`mmpc run CASE --explain`); the names
        summary.json's `stages` times (tests/test_plan.py compares them for every case and
        method). The first stage chooses dt."""
        if not scene.effects.remap:  # the moving mesh's step (mmpc/lagrangian.py)
            return ["lagrange_eos_viscosity_dt", "lagrange_step"]
        gas, _ = resolve_effects(scene)
        parts = scene.particles.active
        if not gas:
            adv = ("particle_sweep" if parts else
                   "advect_materials" if len(scene.materials) > 1 else "advect_cells")
            hist = ["particles_history"] if parts and scene.particles.history else []
            vels = {r.velocity if not callable(r.velocity) else None for r in scene.regions}
            comp = ["advect_compression"] if len(vels) > 1 or None in vels else []
            return (["advection_dt", "face_fluxes"] + (["particles_move"] if parts else [])
                    + hist + comp
                    + [f"{adv}_x", f"{adv}_y"] + (["particles_merge"] if parts else [])
                    + (["particles_band"] if parts and scene.particles.coverage == "band" else [])
                    + ["boundaries"])
        parts = scene.particles.active
        multi = len(scene.materials) > 1
        adv = "particle_sweep" if parts else ("advect_materials" if multi else "advect_cells")
        names = ["eos_viscosity_dt", "pdv_predict", "accelerate"]
        names += ["particles_move"] if parts else []
        names += ["face_fluxes", "pdv_correct"] + (["particles_thermo"] if parts else [])
        names += ["particles_history"] if parts and scene.particles.history else []
        for d in ("x", "y"):
            names += [f"{adv}_{d}", f"advect_mom_{d}"]
            if scene.numerics.ke_fix:
                names.append("ke_to_cells")
        names += ["particles_merge"] if parts else []
        names += ["particles_band"] if parts and scene.particles.coverage == "band" else []
        names.append("boundaries")
        return names

    # -------------------------------------------------------------- boundaries
    def halo_cells(self, *fields):
        s = self.state
        with self.timer("boundaries"):
            for f in fields:
                modes, vals = self.cell_halo[f]
                a = getattr(s, f[0])[f[1]] if isinstance(f, tuple) else getattr(s, f)
                _halo.halo_cells(a, modes, vals, G)

    def halo_nodes(self, ux, uy):
        with self.timer("boundaries"):
            _halo.halo_nodes(ux, self.node_halo["ux"][0], self.node_halo["ux"][1], G)
            _halo.halo_nodes(uy, self.node_halo["uy"][0], self.node_halo["uy"][1], G)

    # -------------------------------------------------------------- stages
    def advection_dt(self):
        """The Courant limit of the frozen velocity field (no gas dynamics): the same formula
        as eos_visc_dt with c = q = 0, so a forced-on run takes the same steps. Computed once:
        a steady field does not change without gas dynamics (advect() only reads it); of a
        time-dependent one, f(x, y, t), the largest |u| at each node over UNSTEADY_SAMPLES
        times from 0 to t_end."""
        if self._advection_dt is not None:
            return self._advection_dt
        s, g, cfl = self.state, self.state.geom, self.scene.control.cfl
        I = g.interior
        with self.timer("advection_dt"):
            dts = []
            fields = (s.ux, s.uy)
            if self.unsteady:
                fields = [np.abs(f) for f in fields]
                for t in np.linspace(0.0, self.scene.control.t_end, UNSTEADY_SAMPLES):
                    for f, u in zip(fields, node_velocity(self.scene, g, t)):
                        np.maximum(f, np.abs(u), out=f)
            for u, h in zip(fields, (g.dxc[None, I[1]], g.dyc[I[0], None])):
                a = np.abs(u)
                m = np.maximum(np.maximum(a[:-1, :-1], a[:-1, 1:]), np.maximum(a[1:, :-1], a[1:, 1:]))
                m = m[I]
                with np.errstate(divide="ignore"):
                    dts.append(np.where(m > 0, cfl * h / np.where(m > 0, m, 1.0), np.inf).min())
        self._advection_dt = float(min(min(dts), 1e300))
        return self._advection_dt

    def timestep(self):
        """EOS, viscosity and the stable dt at time n (interior cells); p, q halos."""
        s, g = self.state, self.state.geom
        with self.timer("eos_viscosity_dt"):
            if self.multi:
                _multi.eos_mm(s.vf, s.rho_m, s.e_m, self.eosp, self.pm, s.p, s.cs,
                              G, G + g.ny, G, G + g.nx)
            dt, control, k, i = _lagrange.eos_visc_dt(
                s.rho, s.e, s.p, s.cs, s.q, s.ux, s.uy, self.axes, self.eos, self.dt_params,
                G, G + g.ny, G, G + g.nx, not self.multi)
        self._dt_control = (_lagrange.DT_CONTROL_NAMES[control], k, i)
        self.halo_cells("p", "q")
        return dt

    @property
    def dt_control(self):
        """What limited the last stable time step, as CloverLeaf reports it: (control, k, i),
        control "sound", "velocity" or "divergence" (_lagrange.DtControl) in cell (k, i)
        (ghost-layer indices; on a Lagrangian mesh its own, no ghosts); None before the first
        step or without gas dynamics. The step's dt may be smaller still (the growth limit,
        dt_max, an output time: choose_dt)."""
        return self.lag.dt_control if self.lag is not None else self._dt_control

    def lagrange(self, dt):
        s, g = self.state, self.state.geom
        ny, nx = g.ny, g.nx
        with self.timer("pdv_predict"):
            if self.multi:
                _multi.pdv_mm(True, dt, s.vf, s.rho_m, s.e_m, self.eosp, self.pm, s.q, s.ux,
                              s.uy, s.vfx, s.vfy, g.dxc, g.dyc, g.rc, g.ry, s.p, s.rho, s.e,
                              self.dvm, G, G + ny, G, G + nx)
            else:
                _lagrange.pdv_predict(dt, s.rho, s.e, s.p, s.q, s.ux, s.uy, self.axes, self.eos,
                                      G, G + ny, G, G + nx)
        self.halo_cells("p")
        with self.timer("accelerate"):
            _lagrange.accelerate(dt, s.rho, s.p, s.q, s.ux, s.uy, s.ux1, s.uy1, self.axes,
                                 G, G + ny + 1, G, G + nx + 1)
        self.halo_nodes(s.ux1, s.uy1)
        if self.part is not None:
            self.move_particles(dt, s.ux1, s.uy1)
        with self.timer("face_fluxes"):
            _lagrange.face_fluxes(dt, s.ux, s.uy, s.ux1, s.uy1, self.axes, s.vfx, s.vfy)
        if self.part is not None:
            before = (s.vf.copy(), s.rho_m.copy(), s.e_m.copy())
        with self.timer("pdv_correct"):
            if self.multi:
                _multi.pdv_mm(False, dt, s.vf, s.rho_m, s.e_m, self.eosp, self.pm, s.q, s.ux,
                              s.uy, s.vfx, s.vfy, g.dxc, g.dyc, g.rc, g.ry, s.p, s.rho, s.e,
                              self.dvm, G, G + ny, G, G + nx)
            else:
                _lagrange.pdv_correct(s.rho, s.e, s.p, s.q, s.vfx, s.vfy, self.axes, s.rho, s.e,
                                      G, G + ny, G, G + nx)
        if self.part is not None:
            self.particle_thermo(*before)
            if self.part.nh:
                self.update_history(dt)
        self.halo_cells("rho", "e", *self.mat_fields)

    # -------------------------------------------------------------- particles
    def move_particles(self, dt, ux1, uy1):
        s, g, P, po = self.state, self.state.geom, self.part, self.scene.particles
        with self.timer("particles_move"):
            _plagrange.move(dt, P.kernel_arrays(), P.n, s.ux, s.uy, ux1, uy1, g.xn, g.yn,
                            self.pwork, po.lam_range[0], po.lam_range[1],
                            po.momentum_correction)

    def particle_thermo(self, vf0, rho0, e0):
        """Formulas (1)-(3) from each material's Lagrangian change in each cell."""
        s, g, P = self.state, self.state.geom, self.part
        with self.timer("particles_thermo"):
            dV = (s.vfx[:, 1:] - s.vfx[:, :-1]) + (s.vfy[1:, :] - s.vfy[:-1, :])
            with np.errstate(divide="ignore", invalid="ignore"):
                r_ratio = np.where(rho0 > 0, s.rho_m / np.where(rho0 > 0, rho0, 1.0), 1.0)
                v_ratio = np.where(vf0 > 0, s.vf * (g.vol + dV) / (vf0 * g.vol), 1.0)
            de = s.e_m - e0
            self.ke_floor_added += _plagrange.thermo(P.kernel_arrays(), P.n, r_ratio, de,
                                                     v_ratio, self.ke_floor_m)

    def init_history(self):
        """History at t = 0: peaks from the initial state, burn 0, origins the positions; the
        grid copy from each material's cell state (0 where the material is absent)."""
        s, P = self.state, self.part
        NONE = _particles.NO_VALUE
        n = P.n
        pc = cell_pressure(s, self.scene)
        for v, name in enumerate(P.history):
            P.h[v, :n] = {"burn_fraction": 0.0, "origin_x": P.x[:n],
                          "origin_y": P.y[:n]}.get(name, NONE)
            if name.startswith("peak_"):
                P.hg[v] = NONE
            else:
                P.hg[v] = 0.0
            if name in ("origin_x", "origin_y"):
                g = s.geom
                X, Y = np.meshgrid(g.xc, g.yc)
                P.hg[v] = (X if name == "origin_x" else Y)[None]
        eosp = self.eosp_all()
        _plagrange.history(self.hist_codes, P.kernel_arrays(), n, eosp, pc, 0.0, self.burn())
        NY, NX = s.rho.shape
        _plagrange.history_grid(self.hist_codes, P.hg, s.vf, s.rho_m, s.e_m, eosp, pc,
                                np.zeros((NY, NX), np.int32), self.is_pmat, 0.0, self.burn(),
                                0, NY, 0, NX)
        P.hg[P.hg == NONE] = 0.0
        self.pc0 = pc  # the pressure field of a run without gas dynamics (it never changes)

    def burn(self):
        """burn_fraction's rate constants (Particles.burn) as the history kernels take them."""
        k, pref, m = self.scene.particles.burn
        return dict(k=k, pref=pref, m=m)

    def eosp_all(self):
        return np.array([m.eos.params() + (1.0 if isinstance(m.eos, Void) else 0.0,)
                         for m in self.scene.materials])

    def update_history(self, dt):
        """The Lagrangian update of the history variables (mmpc.history): particles from their
        own state, the grid copy where a particle material is in grid form; the cell pressure is
        the one the step's PdV work used."""
        s, g, P, po = self.state, self.state.geom, self.part, self.scene.particles
        with self.timer("particles_history"):
            eosp = self.eosp
            pc = s.p if self.gas else self.pc0
            _plagrange.history(self.hist_codes, P.kernel_arrays(), P.n, eosp, pc, dt, self.burn())
            if po.coverage == "band":
                _plagrange.history_grid(self.hist_codes, P.hg, s.vf, s.rho_m, s.e_m, eosp, pc,
                                        self.pband, self.is_pmat, dt, self.burn(),
                                        G, G + g.ny, G, G + g.nx)

    def sweep_grid(self, direction):
        """The particle sweep's grid-side arrays of a direction (_particles.SweepGrid; the y
        sweep's are the transposed views), made once."""
        if self._sweep_grids is None:
            s, g, P = self.state, self.state.geom, self.part
            T = lambda a: a.swapaxes(-1, -2)
            x = dict(vf=s.vf, rho_m=s.rho_m, e_m=s.e_m, rho=s.rho, e=s.e, own=s.vfx, other=s.vfy,
                     vol=g.vol, mf=s.mfx, ef=s.efx, fv=self.fx[0], fm=self.fx[1], fe=self.fx[2],
                     pfm=self.pfx, has_p=self.has_p, pband=self.pband, pV=self.psum[0],
                     pM=self.psum[1], pE=self.psum[2], gone=self.pgone, ratio=self.pratio,
                     hg=P.hg, hf=self.hfx, hp=self.hp)
            y = {k: T(a) for k, a in x.items()}
            y.update(own=s.vfy.T, other=s.vfx.T, mf=s.mfy.T, ef=s.efy.T, fv=T(self.fy[0]),
                     fm=T(self.fy[1]), fe=T(self.fy[2]), pfm=T(self.pfy), hf=T(self.hfy))
            common = dict(is_pmat=self.is_pmat, hmax=self.hist_max)
            self._sweep_grids = {
                "x": _particles.SweepGrid(0, False, G, edges=g.xn, ocent=g.yc, owid=g.dyc,
                                          odiv=g.rc, **x, **common),
                "y": _particles.SweepGrid(1, not g.planar, G, edges=g.yn, ocent=g.xc,
                                          owid=g.dxc, odiv=self.ones_x, **y, **common)}
        return self._sweep_grids[direction]

    def particle_sweep(self, direction, first):
        g, P = self.state.geom, self.part
        nfaces = (g.ny + 2 * G + 1) * (g.nx + 2 * G + 1)
        # a sweep splits each particle at most once at each face of its cell, makes at most
        # FACE_ROOM slabs a face where the flux needs more and one particle a face per material
        # entering on particles (conflict b): room for that (the kernel checks)
        P.ensure(2 * P.n + (5 + len(self.scene.materials)) * nfaces)
        lines = g.ny if direction == "x" else g.nx
        with self.timer(f"particle_sweep_{direction}"):
            P.n, P.next_id = _particles.particle_sweep(
                self.sweep_grid(direction), P.kernel_arrays(), self.pwork, P.n, P.next_id,
                first, self.scene.numerics.remap_order, self.method_code, G - 1, G + lines + 1,
                self.method_code == _particles.Method.MPM or self.gas)
            self.drop_outside()

    def update_band(self):
        """Band coverage (§6): particles only in each material's interface band, recomputed
        after the sweeps. Particles of cells that left the band are removed (their cell already
        holds their state, §8); cells that entered it get particles from the cell state."""
        from .particles import band, lattice, seed_cells, store_back
        s, P, po = self.state, self.part, self.scene.particles
        with self.timer("particles_band"):
            bits = np.zeros(s.rho.shape, np.int32)
            masks = {}
            for m in self.pmats:
                masks[m] = band(s, m)
                bits |= np.where(masks[m], 1 << m, 0).astype(np.int32)
            n = P.n
            pk, pi, mat = P.pk[:n], P.pi[:n], P.mat[:n]
            keep = (bits[pk, pi] >> mat) & 1 == 1
            if not keep.all():
                if P.nh:
                    store_back(P, ~keep, self.hist_max)
                P.keep(keep)
            lat = po.lattice or lattice(po.ppc)
            for m in self.pmats:
                n = P.n
                has = np.zeros(s.rho.shape, bool)
                sel = P.mat[:n] == m
                has[P.pk[:n][sel], P.pi[:n][sel]] = True
                need = masks[m] & (s.vf[m] > 0) & ~has
                seed_cells(s, P, m, np.nonzero(need), lat)
            self.pband[...] = bits

    def drop_outside(self):
        """Particles that left through an open side: booked per material and side, removed."""
        g, P = self.state.geom, self.part
        n = P.n
        pk, pi = P.pk[:n], P.pi[:n]
        out = [pi < G, pi >= G + g.nx, pk < G, pk >= G + g.ny]
        gone = out[0] | out[1] | out[2] | out[3]
        # in a ghost cell (booked by the face fluxes, pfx / pfy) or deleted into the grid form
        # (conflict a): their volume is 0 now
        dead = gone | (P.vol[:n] <= 0)
        if dead.any():
            P.keep(~dead)

    def merge_particles(self):
        g, P, po = self.state.geom, self.part, self.scene.particles
        with self.timer("particles_merge"):
            merged = _pmerge.merge(P.kernel_arrays(), P.n, self.pwork, g.xn, g.yn, g.vol,
                                   po.merge_distance, po.min_volume, po.nmax, self.hist_max,
                                   not g.planar)
            if merged:
                P.keep(P.vol[:P.n] > 0)

    def advect(self, dt):
        """No gas dynamics: fluxes of the frozen velocity, then cell advection only. Where the
        frozen field is not divergence-free on the grid (a rotation beside a wall), the material
        is compressed or expanded by it first, mass kept (rho *= V / (V + dV), particles too),
        as the Lagrangian stage would: the sweeps start from the Lagrangian volume V + dV."""
        s, g = self.state, self.state.geom
        if self.unsteady:
            # a time-dependent field at the step's middle (second order in time)
            with self.timer("face_fluxes"):
                s.ux[...], s.uy[...] = node_velocity(self.scene, g, s.t + 0.5 * dt)
                self.halo_nodes(s.ux, s.uy)
        with self.timer("face_fluxes"):
            _lagrange.face_fluxes(dt, s.ux, s.uy, s.ux, s.uy, self.axes, s.vfx, s.vfy)
        if self.part is not None:
            self.move_particles(dt, s.ux, s.uy)
        dV = (s.vfx[:, 1:] - s.vfx[:, :-1]) + (s.vfy[1:, :] - s.vfy[:-1, :])
        if np.any(dV[g.interior] != 0.0):
            with self.timer("advect_compression"):
                ratio = g.vol / (g.vol + dV)
                ratio[~np.isfinite(ratio)] = 1.0
                s.rho[...] *= ratio
                if self.multi:
                    s.rho_m[...] *= ratio[None]
                if self.part is not None:
                    P = self.part
                    nm = len(self.scene.materials)
                    r3 = np.ascontiguousarray(np.broadcast_to(ratio, (nm,) + ratio.shape))
                    _plagrange.thermo(P.kernel_arrays(), P.n, r3, np.zeros_like(r3), 1.0 / r3,
                                      self.ke_floor_m)
            self.halo_cells("rho", *[f for f in self.mat_fields if f[0] == "rho_m"])
        if self.part is not None and self.part.nh:
            self.update_history(dt)

    def sweep(self, direction, first):
        s, g = self.state, self.state.geom
        ny, nx = g.ny, g.nx
        order = self.scene.numerics.remap_order
        ke_fix = self.scene.numerics.ke_fix
        if self.part is not None:
            self.particle_sweep(direction, first)
        elif self.multi:
            with self.timer(f"advect_materials_{direction}"):
                if direction == "x":
                    _multi.advect_mm(first, order, s.vf, s.rho_m, s.e_m, s.vfx, s.vfy, g.vol,
                                     s.mfx, s.efx, *self.fx, s.rho, s.e, self.avail_t, self.cls_t,
                                     G - 1, G + ny + 1, self.prev)
                else:
                    T = lambda a: a.transpose(0, 2, 1)
                    _multi.advect_mm(first, order, T(s.vf), T(s.rho_m), T(s.e_m), s.vfy.T,
                                     s.vfx.T, g.vol.T, s.mfy.T, s.efy.T,
                                     *[T(a) for a in self.fy], s.rho.T, s.e.T, self.avail_t,
                                     self.cls_t, G - 1, G + nx + 1, self.prev)
        elif direction == "x":
            with self.timer("advect_cells_x"):
                _remap.advect_cells_x(first, order, s.rho, s.e, s.vfx, s.vfy, s.mfx, s.efx,
                                      g.dxc, g.dyc, g.rc, G - 1, G + ny + 1)
        else:
            with self.timer("advect_cells_y"):
                _remap.advect_cells_y(first, order, s.rho, s.e, s.vfx, s.vfy, s.mfy, s.efy,
                                      g.dxc, g.dyc, g.rc, G - 1, G + nx + 1)
        if self.open_sides:
            self.book_boundaries(direction)
        self.halo_cells("rho", "e", *self.mat_fields)
        if not self.gas:
            return
        if direction == "x":
            with self.timer("advect_mom_x"):
                _remap.advect_mom_x(first, order, s.rho, s.ux1, s.uy1, s.vfx, s.vfy, s.mfx,
                                    g.dxc, g.dyc, g.rc, *s.w1, s.dk, ke_fix,
                                    G, G + ny + 1, G, G + nx + 1)
        else:
            with self.timer("advect_mom_y"):
                _remap.advect_mom_y(first, order, s.rho, s.ux1, s.uy1, s.vfx, s.vfy, s.mfy,
                                    g.dxc, g.dyc, g.rc, *s.w2, s.dk, ke_fix,
                                    G, G + ny + 1, G, G + nx + 1)
        if ke_fix:
            floor = self.ke_floor_m
            with self.timer("ke_to_cells"):
                if self.multi:
                    self.ke_floor_added += _multi.ke_to_materials(
                        s.dk, s.vf, s.rho_m, s.e_m, s.e, s.rho, g.vol, floor, G, G + ny, G, G + nx)
                    if self.part is not None:
                        P = self.part
                        self.ke_floor_added += _plagrange.ke_to_particles(
                            s.dk, P.kernel_arrays(), P.n, floor)
                else:
                    self.ke_floor_added += _remap.ke_to_cells(s.dk, s.e, s.rho, g.vol,
                                                              floor[0], G, G + ny, G, G + nx)
            self.halo_cells("e", *[f for f in self.mat_fields if f[0] == "e_m"])
        self.halo_nodes(s.ux1, s.uy1)

    def book_boundaries(self, direction):
        """Mass (per material) and internal energy through the open sides in this sweep."""
        s, g = self.state, self.state.geom
        k, i = g.interior
        if direction == "x":
            sides = ((0, -1.0, (slice(None), k, G)), (1, 1.0, (slice(None), k, G + g.nx)))
            fm = self.fx[1] if self.multi else s.mfx[None]
            if self.part is not None:
                fm = fm + self.pfx
            fe = s.efx[None]
        else:
            sides = ((2, -1.0, (slice(None), G, i)), (3, 1.0, (slice(None), G + g.ny, i)))
            fm = self.fy[1] if self.multi else s.mfy[None]
            if self.part is not None:
                fm = fm + self.pfy
            fe = s.efy[None]
        for side, sign, idx in sides:
            if side not in self.open_sides:
                continue
            per_mat = sign * fm[idx].sum(axis=1)
            self.mass_out_m[:, side] += per_mat
            self.mass_out[side] += per_mat.sum()
            self.ie_out[side] += sign * fe[idx].sum()

    def step(self, dt):
        """Advance the state by dt (the Lagrangian stage, then the remap)."""
        s = self.state
        if self.lag is not None:  # a pure Lagrangian run: the mesh moves, no remap
            with self.timer("lagrange_step"):
                self.lag.step(dt)
                self.lag.sync(s)
            s.t += dt
            s.step += 1
            s.dt_prev = dt
            return
        if self.gas:
            self.lagrange(dt)
        else:
            self.advect(dt)
        dirs = ("x", "y") if s.step % 2 == 0 else ("y", "x")
        self.sweep(dirs[0], True)
        self.sweep(dirs[1], False)
        if self.part is not None:
            self.merge_particles()
            if self.scene.particles.coverage == "band":
                self.update_band()  # cells that joined the band get particles
            self.n_max = max(self.n_max, self.part.n)
        if self.gas:
            s.ux, s.ux1 = s.ux1, s.ux
            s.uy, s.uy1 = s.uy1, s.uy
        s.t += dt
        s.step += 1
        s.dt_prev = dt

    def choose_dt(self, t_target):
        """The step's dt: stability limit, growth limit, dt_max, landing on t_target."""
        c, num = self.scene.control, self.scene.numerics
        if self.lag is not None:
            with self.timer("lagrange_eos_viscosity_dt"):
                dt = self.lag.timestep()
        else:
            dt = self.timestep() if self.gas else self.advection_dt()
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
