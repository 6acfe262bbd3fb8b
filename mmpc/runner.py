"""mmpc.run: the time loop, snapshots at output times, checkpoints, summary.json."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import io
from .driver import SIDES, Hydro
from .scene import Scene
from .state import State
from .state import cell_pressure as state_cell_pressure

CHECKPOINT = "checkpoint.npz"


@dataclass
class Result:
    state: State
    summary: dict
    hydro: Hydro = field(repr=False)


def snapshot_fields(state: State, scene: Scene):
    """Cell and point arrays of the contract (interior only)."""
    g = state.geom
    I = g.interior
    cells = {
        "density": state.rho[I],
        "pressure": cell_pressure(state, scene),
        "specific_internal_energy": state.e[I],
    }
    for m, mat in enumerate(scene.materials):
        cells[f"vf_{mat.name}"] = state.vf[m][I]
        cells[f"density_{mat.name}"] = state.rho_m[m][I]
    N = g.interior_nodes
    vel = np.zeros(state.ux[N].shape + (3,))
    vel[..., 0] = state.ux[N]
    vel[..., 1] = state.uy[N]
    return cells, {"velocity": vel}


def cell_pressure(state: State, scene: Scene):
    """Sum over materials of vf * P(rho_m, e_m) on the interior cells."""
    return state_cell_pressure(state, scene)[state.geom.interior]


def material_totals(state: State):
    """Per material (mass, energy): internal energy plus the material's mass share of each
    cell's kinetic energy; with one material the totals of the grid."""
    g = state.geom
    I = g.interior
    ke_cell = state.kinetic_energy_cells()
    m_cell = (state.rho * g.vol)[I]
    out = []
    for m in range(state.nmat):
        if state.nmat == 1:
            mass, ie = state.mass(), state.internal_energy()
            share = 1.0
        else:
            mass, ie = state.material_mass(m), state.material_internal_energy(m)
            mm = (state.vf[m] * state.rho_m[m])[I] * g.vol[I]
            share = np.where(m_cell > 0, mm / np.where(m_cell > 0, m_cell, 1.0), 0.0)
        out.append((mass, ie + float(np.sum(share * ke_cell))))
    return out


class Output:
    """The VTK series of one run folder."""

    def __init__(self, out: Path, entries=None):
        self.out = out
        self.entries = list(entries or [])

    def write(self, state, scene, part=None, mesh=None):
        g = state.geom
        j = len(self.entries)
        name = f"grid_{j:04d}.vts" if mesh is not None else f"grid_{j:04d}.vtr"
        cells, points = snapshot_fields(state, scene)
        if part is not None:
            n = part.n
            arrays = {
                "material": part.mat[:n], "volume": part.vol[:n], "density": part.rho[:n],
                "specific_internal_energy": part.e[:n], "mass": part.rho[:n] * part.vol[:n],
                "id": part.pid[:n], "lineage": part.lin[:n],
                # the box the particle stands for (docs/method.md, "Particles as boxes")
                "box_width_x": part.wx[:n], "box_width_y": part.wy[:n]}
            for v, hname in enumerate(part.history):  # Lagrangian history (mmpc.history)
                arrays[hname] = part.h[v, :n]
            io.write_points(self.out / f"particles_{j:04d}.vtp", part.x[:n], part.y[:n], arrays)
        if mesh is not None:  # a pure Lagrangian run: the moved mesh
            io.write_structured(self.out / name, mesh.X, mesh.Y, cells, points)
        else:
            io.write_grid(self.out / name, g.xn[g.interior_nodes[1]], g.yn[g.interior_nodes[0]],
                          cells, points)
        self.entries.append((state.t, name))
        io.write_pvd(self.out / "run.pvd", self.entries)


def _totals(hydro: Hydro):
    s = hydro.state
    return s.mass(), s.internal_energy() + s.kinetic_energy(), material_totals(s)


@contextmanager
def _stop_on_signals():
    """SIGINT / SIGTERM set a flag instead of raising: the run ends after the step in progress
    (a signal in the middle of a step would leave a half-updated state) and checkpoints."""
    stop = {"signal": None}
    old = {}
    if threading.current_thread() is threading.main_thread():
        def handler(signum, frame):
            stop["signal"] = signum
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)
    try:
        yield stop
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _save_checkpoint(out, hydro, n_out, wall, writer, totals0, n_initial, scene, case, method):
    """Every array the next step reads and the run's scalars, atomically: a crash while
    writing leaves the previous checkpoint whole."""
    s, part = hydro.state, hydro.part
    mass0, energy0, mat0 = totals0
    arrays = {k: v for k, v in s.arrays().items()}
    arrays.update(_t=np.float64(s.t), _dt_prev=np.float64(s.dt_prev),
                  _mass_out=hydro.mass_out, _ie_out=hydro.ie_out,
                  _ke_floor=np.float64(hydro.ke_floor_added))
    if part is not None:
        arrays.update(part.arrays())
        arrays["_pband"] = hydro.pband  # which cells hold which materials on particles
    if hydro.lag is not None:
        arrays.update(hydro.lag.arrays())  # the moved mesh and the cell masses
    pcount = {"initial": n_initial, "final": part.n if part else 0,
              "max": hydro.n_max if part else 0}
    meta = {"step": s.step, "n_out": n_out, "mass0": mass0, "energy0": energy0,
            "materials0": mat0, "mass_out_m": hydro.mass_out_m.tolist(),
            "particles": pcount, "next_id": part.next_id if part else 0,
            "wall_s": wall, "entries": writer.entries, "case": case or scene.name,
            "method": method, "params": dict(scene.params),
            "coverage": scene.particles.coverage if part is not None else None}
    io.save_checkpoint(out / CHECKPOINT, arrays, meta)


def run(scene: Scene, out=None, *, method: str = "grid", max_steps: Optional[int] = None,
        restart: bool = False, progress: bool = False, analyse: Optional[Callable] = None,
        on_step: Optional[Callable] = None, case: Optional[str] = None,
        monitor=None) -> Result:
    """Run `scene` to its t_end (or for max_steps steps) and return the final state and summary.

    out: run folder for run.pvd, snapshots, checkpoint and summary.json (None: write nothing).
    restart: continue from the checkpoint in `out` (bit for bit as if never stopped).
    analyse(state, scene) -> {"errors": {...}, "diagnostics": {...}} for the summary.
    on_step(hydro): called after every step (debug invariants).
    monitor: a case's per-step diagnostic, called as monitor(hydro) after every step (and once
    at the start); monitor.diagnostics() is merged into the summary's diagnostics.
    """
    hydro = Hydro(scene)
    s = hydro.state
    outputs = scene.control.output_times()
    out = Path(out) if out is not None else None
    n_out = 0
    writer = None
    if restart:
        for tmp in out.glob(".*.tmp*"):  # half-written files of a killed run (io.atomic_path)
            tmp.unlink()
        arrays, meta = io.load_checkpoint(out / CHECKPOINT)
        for k, v in arrays.items():
            if k.startswith("_") or k.startswith("p_"):
                continue
            getattr(s, k)[...] = v
        s.t, s.step, s.dt_prev = float(arrays["_t"]), int(meta["step"]), float(arrays["_dt_prev"])
        hydro.mass_out[:] = arrays["_mass_out"]
        hydro.ie_out[:] = arrays["_ie_out"]
        hydro.ke_floor_added = float(arrays.get("_ke_floor", 0.0))
        # outputs already passed (the same as the saved count unless t_end changed)
        n_out = sum(1 for o in outputs if o <= s.t)
        mass0, energy0, mat0 = meta["mass0"], meta["energy0"], meta["materials0"]
        hydro.mass_out_m[...] = np.array(meta["mass_out_m"])
        n_initial = meta["particles"]["initial"]
        if hydro.part is not None:
            hydro.part.load({k: v for k, v in arrays.items() if k.startswith("p_")},
                            meta["next_id"])
            hydro.n_max = meta["particles"]["max"]
            if "_pband" in arrays:
                hydro.pband[...] = arrays["_pband"]
        if hydro.lag is not None:
            hydro.lag.load(arrays, s)
        wall_before = meta["wall_s"]
        writer = Output(out, meta["entries"])
    else:
        mass0, energy0, mat0 = _totals(hydro)
        wall_before = 0.0
        n_initial = hydro.part.n if hydro.part is not None else 0
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            writer = Output(out)
            writer.write(s, scene, hydro.part, hydro.lag)

    if monitor is not None:
        monitor(hydro)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=scene.control.t_end, initial=s.t, unit="t", file=sys.stderr,
                   bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}]{postfix}")
    limit = max_steps if max_steps is not None else scene.control.max_steps
    steps_here = 0
    t0 = time.perf_counter()
    interrupted = False
    stopped_by = None
    with _stop_on_signals() as stop:
        while n_out < len(outputs):
            target = outputs[n_out]
            dt = hydro.choose_dt(target)
            if not (dt > 0 and math.isfinite(dt)):
                raise FloatingPointError(f"time step {dt!r} at t = {s.t}, step {s.step}")
            t_before = s.t
            hydro.step(dt)
            if t_before + dt >= target or dt == target - t_before:
                s.t = target  # land exactly on the output time
            steps_here += 1
            if not (math.isfinite(float(np.sum(s.rho))) and math.isfinite(float(np.sum(s.e)))):
                # cheap guard (two sums a step): never report a run of NaN as complete
                raise FloatingPointError(f"density or energy not finite at t = {s.t:.6g}, "
                                         f"step {s.step} (run with --check to find the first "
                                         f"bad cell)")
            if on_step is not None:
                on_step(hydro)
            if monitor is not None:
                monitor(hydro)
            if bar is not None:
                bar.update(s.t - t_before)
                bar.set_postfix_str(f"step={s.step} dt={dt:.3g}", refresh=False)
            if s.t == target:
                n_out += 1
                if writer is not None:
                    writer.write(s, scene, hydro.part, hydro.lag)
                    # with every snapshot a checkpoint: a run killed later restarts from here
                    if n_out < len(outputs):
                        _save_checkpoint(out, hydro, n_out, time.perf_counter() - t0 + wall_before,
                                         writer, (mass0, energy0, mat0), n_initial, scene, case,
                                         method)
            if steps_here >= limit and n_out < len(outputs):
                interrupted = True
                break
            if stop["signal"] is not None and n_out < len(outputs):
                interrupted = True
                stopped_by = signal.Signals(stop["signal"]).name
                break
    wall = time.perf_counter() - t0 + wall_before
    if bar is not None:
        bar.close()

    mass, energy, mat = _totals(hydro)
    part = hydro.part
    pcount = {"initial": n_initial, "final": part.n if part else 0,
              "max": hydro.n_max if part else 0}
    out_m = hydro.mass_out_m
    ana = analyse(s, scene) if (analyse is not None and not interrupted) else {}
    if monitor is not None:
        ana.setdefault("diagnostics", {}).update(monitor.diagnostics())
    g = s.geom
    rho = s.rho[g.interior]
    summary = {
        "case": case or scene.name, "method": scene.particles.method if part else method, "geometry": scene.grid.geometry,
        "nx": scene.grid.nx, "ny": scene.grid.ny, "t_end": scene.control.t_end, "t": s.t,
        "steps": s.step, "wall_s": round(wall, 4), "complete": not interrupted,
        "params": dict(scene.params),
        "effects": {"gas_dynamics": hydro.gas, "why": hydro.gas_reason,
                    "viscosity": scene.effects.viscosity},
        "materials": [{
            "name": m.name,
            "particles": (scene.particles.coverage
                          if part is not None and m.name in scene.particles.materials
                          else "none"),
            "mass0": mat0[j][0], "mass": mat[j][0],
            "energy0": mat0[j][1], "energy": mat[j][1],
            "mass_out": dict(zip(SIDES, out_m[j].tolist())),
        } for j, m in enumerate(scene.materials)],
        "internal_energy_out": dict(zip(SIDES, hydro.ie_out.tolist())),
        "total_energy0": energy0, "total_energy": energy,
        # energy the kinetic-energy return's floor added (Numerics.ke_floor; cold gas only)
        "energy_floor_added": hydro.ke_floor_added,
        "particles": pcount,
        "density_min": float(rho.min()), "density_max": float(rho.max()),
        "errors": ana.get("errors", {}), "diagnostics": ana.get("diagnostics", {}),
        "stages": hydro.timer.report(),
        "threads": hydro.threads,  # of the line-parallel sweeps (the results do not depend on it)
    }
    if stopped_by:
        summary["stopped_by"] = stopped_by
    if out is not None:
        _save_checkpoint(out, hydro, n_out, wall, writer, (mass0, energy0, mat0), n_initial,
                         scene, case, method)
        io.write_json(out / "summary.json", summary)
    return Result(s, summary, hydro)
