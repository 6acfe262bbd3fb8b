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
from .io import folder
from .driver import SIDES, Hydro
from .scene import Scene, SceneError
from .state import State
from .state import cell_pressure as state_cell_pressure

CHECKPOINT = "checkpoint.npz"


@dataclass
class Result:
    """A finished run: the final state, the summary (summary.json's contents) and the step
    object; fields(), particles() and to_pyvista() give its arrays without ghost cells."""
    state: State
    summary: dict
    hydro: Hydro = field(repr=False)

    def fields(self) -> dict:
        """Interior arrays by name (copies): cell arrays (ny, nx) as in the grid snapshots,
        `velocity` at the nodes (ny+1, nx+1, 3)."""
        return fields_of(self.hydro)

    def particles(self) -> dict:
        """The particles' arrays by name (x, y and those of particles_NNNN.vtp); empty
        arrays for a run without particles."""
        return particles_of(self.hydro)

    def to_pyvista(self):
        """(grid, particles): a pyvista RectilinearGrid (StructuredGrid for a moving mesh)
        with the cell and point arrays, and a PolyData of the particles (None without)."""
        return to_pyvista(self.hydro)


def particle_arrays(part, state: State):
    """Point arrays of the particle cloud (docs/method.md, "Particles as boxes"); cell_i,
    cell_j: the 0-based interior indices of the cell holding each particle (a split part on a
    face cannot be placed by its position)."""
    from .state import G
    n = part.n
    arrays = {
        "material": part.mat[:n], "volume": part.vol[:n], "density": part.rho[:n],
        "specific_internal_energy": part.e[:n], "mass": part.rho[:n] * part.vol[:n],
        "id": part.pid[:n], "lineage": part.lin[:n],
        "cell_i": part.pi[:n] - G, "cell_j": part.pk[:n] - G,
        "box_width_x": part.wx[:n], "box_width_y": part.wy[:n]}
    for v, hname in enumerate(part.history):  # Lagrangian history (mmpc.history)
        arrays[hname] = part.h[v, :n]
    return arrays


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
        names = [m.name for m in scene.materials]
        pname = ""
        if part is not None:
            pname = f"particles_{j:04d}.vtp"
            io.write_points(self.out / pname, part.x[:part.n], part.y[:part.n],
                            particle_arrays(part, state), time=state.t, names=names)
        if mesh is not None:  # a pure Lagrangian run: the moved mesh
            io.write_structured(self.out / name, mesh.X, mesh.Y, cells, points, time=state.t,
                                names=names)
        else:
            io.write_grid(self.out / name, g.xn[g.interior_nodes[1]], g.yn[g.interior_nodes[0]],
                          cells, points, time=state.t, names=names)
        self.entries.append((state.t, name, pname))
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


def _save_checkpoint(out, hydro, n_out, wall, writer, totals0, n_initial, scene, case, method,
                     script=None):
    """The run's checkpoint (Hydro.checkpoint: state | store | mesh) and the run's metadata,
    atomically: a crash while writing leaves the previous checkpoint whole."""
    s, part = hydro.state, hydro.part
    mass0, energy0, mat0 = totals0
    pcount = {"initial": n_initial, "final": part.n if part else 0,
              "max": s.books.n_max if part else 0}
    meta = {"step": s.step, "n_out": n_out, "mass0": mass0, "energy0": energy0,
            "materials0": mat0, "particles": pcount, "wall_s": wall, "entries": writer.entries,
            "case": case or scene.name, "method": method, "params": dict(scene.params),
            "coverage": scene.particles.coverage if part is not None else None}
    if script is not None:  # a restart rebuilds the case from this script, if unchanged
        from .cases import script_hash
        meta.update(script=str(Path(script).resolve()), script_sha256=script_hash(script))
    io.save_checkpoint(out / CHECKPOINT, hydro.checkpoint(), meta)


def _restore(scene, out, threads):
    """The run a folder's checkpoint holds (older schemas kept their books in the metadata)."""
    for tmp in out.glob(".*.tmp*"):  # half-written files of a killed run (io.atomic_path)
        tmp.unlink()
    arrays, meta = folder.read_checkpoint(out)
    if "_schema" not in arrays:  # schema 1
        arrays = dict(arrays, _step=meta["step"], _mass_out_m=np.array(meta["mass_out_m"]),
                      _n_max=meta["particles"]["max"], _next_id=meta.get("next_id", 0))
        arrays.setdefault("_ke_floor", 0.0)
    return Hydro.from_checkpoint(scene, arrays, threads=threads), meta


def env_threads() -> int:
    """MMPC_THREADS (`mmpc run --threads N` sets it), else 1."""
    import os
    from .driver import MAX_THREADS
    n = os.environ.get("MMPC_THREADS", "").strip()
    if not n:
        return 1
    if not n.isdigit() or not 1 <= int(n) <= MAX_THREADS:
        raise SceneError(f"MMPC_THREADS: got {n!r}, allowed an integer in [1, {MAX_THREADS}]")
    return int(n)


def run(scene: Scene, out=None, *, method: str = "grid", max_steps: Optional[int] = None,
        restart: bool = False, progress: bool = False, analyse: Optional[Callable] = None,
        on_step: Optional[Callable] = None, case: Optional[str] = None,
        monitor=None, on_output: Optional[Callable] = None, overwrite: bool = False,
        script=None, command=None, threads: Optional[int] = None) -> Result:
    """Run `scene` to its t_end (or for max_steps steps) and return the final state and summary.

    out: run folder for run.pvd, snapshots, checkpoint and summary.json (None: write nothing);
    the run holds the folder's lock (a second run into it is refused); overwrite: clear the
    folder's run files first.
    restart: continue from the checkpoint in `out` (bit for bit as if never stopped).
    analyse(state, scene) -> {"errors": {...}, "diagnostics": {...}} for the summary; if it
    raises, the summary records the failure (`analyse_failed`) and is written all the same.
    on_step(hydro): called after every step (debug invariants).
    monitor: a case's per-step diagnostic, called as monitor(hydro) after every step (and once
    at the start); monitor.diagnostics() is merged into the summary's diagnostics.
    on_output(snapshot): called at the start and at every output time with a Snapshot (t,
    fields(), particles()): an in-memory series.
    script, command: the case script and the command line, recorded for restarts and the
    summary.
    threads: of the line-parallel sweeps (the results do not depend on it); None: the
    environment's MMPC_THREADS, else 1.
    """
    threads = env_threads() if threads is None else threads
    if out is None:
        return _run(scene, None, method, max_steps, restart, progress, analyse, on_step, case,
                    monitor, on_output, script, command, threads)
    out = Path(out)
    if not restart:
        folder.run_folder(out, overwrite=True)  # creatable and writable: one line if not
    with folder.lock(out):
        if overwrite and not restart:
            folder.clear_run_files(out)
        return _run(scene, out, method, max_steps, restart, progress, analyse, on_step, case,
                    monitor, on_output, script, command, threads)


@dataclass
class Snapshot:
    """The state at an output time (on_output's argument): valid during the call only."""
    t: float
    hydro: Hydro = field(repr=False)

    def fields(self):
        return fields_of(self.hydro)

    def particles(self):
        return particles_of(self.hydro)


def fields_of(hydro: Hydro) -> dict:
    """Interior arrays by name, copies: the snapshot's cell arrays (ny, nx) and the node
    velocity (ny+1, nx+1, 3)."""
    cells, points = snapshot_fields(hydro.state, hydro.scene)
    return {k: np.array(v) for k, v in {**cells, **points}.items()}


def particles_of(hydro: Hydro) -> dict:
    """The particles' point arrays (x, y and those of particles_NNNN.vtp), copies; empty
    arrays without particles."""
    part = hydro.part
    if part is None:
        return {"x": np.zeros(0), "y": np.zeros(0)}
    out = {"x": part.x[:part.n].copy(), "y": part.y[:part.n].copy()}
    out.update({k: np.array(v) for k, v in particle_arrays(part, hydro.state).items()})
    return out


def _run(scene, out, method, max_steps, restart, progress, analyse, on_step, case, monitor,
         on_output, script, command, threads) -> Result:
    outputs = scene.control.output_times()
    out = Path(out) if out is not None else None
    n_out = 0
    writer = None
    if restart:
        hydro, meta = _restore(scene, out, threads)
        s = hydro.state
        # outputs already passed (the same as the saved count unless t_end changed)
        n_out = sum(1 for o in outputs if o <= s.t)
        mass0, energy0, mat0 = meta["mass0"], meta["energy0"], meta["materials0"]
        n_initial = meta["particles"]["initial"]
        wall_before = meta["wall_s"]
        writer = Output(out, meta["entries"])
    else:
        hydro = Hydro(scene, threads=threads)
        s = hydro.state
        mass0, energy0, mat0 = _totals(hydro)
        wall_before = 0.0
        n_initial = hydro.part.n if hydro.part is not None else 0
        if out is not None:
            writer = Output(out)
            writer.write(s, scene, hydro.part, hydro.lag)
        if on_output is not None:
            on_output(Snapshot(s.t, hydro))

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
                npart = f" particles={hydro.part.n}" if hydro.part is not None else ""
                bar.set_postfix_str(f"step={s.step} dt={dt:.3g}{npart}", refresh=False)
            if s.t == target:
                n_out += 1
                if on_output is not None:
                    on_output(Snapshot(s.t, hydro))
                if writer is not None:
                    writer.write(s, scene, hydro.part, hydro.lag)
                    # with every snapshot a checkpoint: a run killed later restarts from here
                    if n_out < len(outputs):
                        _save_checkpoint(out, hydro, n_out, time.perf_counter() - t0 + wall_before,
                                         writer, (mass0, energy0, mat0), n_initial, scene, case,
                                         method, script)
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
    ana, failed = {}, None
    if analyse is not None and not interrupted:
        try:
            ana = analyse(s, scene)
        except Exception as e:  # the summary is kept, the failure recorded in it
            failed = f"{type(e).__name__}: {e}"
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
        # what limited the last step (sound, velocity or divergence) and in which cell [k, i]
        "dt_control": _dt_control(hydro),
    }
    summary.update(provenance(command))
    if failed:
        summary["analyse_failed"] = failed
    if stopped_by:
        summary["stopped_by"] = stopped_by
    if out is not None:
        _save_checkpoint(out, hydro, n_out, wall, writer, (mass0, energy0, mat0), n_initial,
                         scene, case, method, script)
        io.write_json(out / "summary.json", summary)
    return Result(s, summary, hydro)


def provenance(command=None) -> dict:
    """What made the run: mmpc's version, the git commit of a checkout (when known), and the
    command line (None from Python)."""
    import subprocess
    from . import __version__
    commit = None
    root = Path(__file__).resolve().parent.parent
    if (root / ".git").exists():
        try:
            r = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                               capture_output=True, text=True, timeout=5)
            commit = r.stdout.strip() or None
        except (OSError, subprocess.SubprocessError):
            pass
    return {"mmpc_version": __version__, "git_commit": commit,
            "command": list(command) if command is not None else None}


def to_pyvista(hydro: Hydro):
    """The run's state as pyvista objects (Result.to_pyvista)."""
    import pyvista as pv
    s = hydro.state
    g = s.geom
    cells, points = snapshot_fields(s, hydro.scene)
    if hydro.lag is not None:
        X, Y = hydro.lag.X, hydro.lag.Y  # (ny+1, nx+1); transposed, pyvista's points run x fastest
        grid = pv.StructuredGrid(X.T, Y.T, np.zeros_like(X.T))
    else:
        grid = pv.RectilinearGrid(g.xn[g.interior_nodes[1]], g.yn[g.interior_nodes[0]],
                                  np.zeros(1))
    for k, v in cells.items():  # x fastest, as in the snapshots
        grid.cell_data[k] = np.asarray(v).ravel()
    for k, v in points.items():
        v = np.asarray(v)
        grid.point_data[k] = v.reshape(-1, v.shape[-1]) if v.ndim == 3 else v.ravel()
    grid.field_data["TimeValue"] = [s.t]
    cloud = None
    if hydro.part is not None:
        p = particles_of(hydro)
        xyz = np.column_stack([p["x"], p["y"], np.zeros(len(p["x"]))])
        cloud = pv.PolyData(xyz)
        for k, v in p.items():
            if k not in ("x", "y"):
                cloud.point_data[k] = v
        cloud.field_data["TimeValue"] = [s.t]
    return grid, cloud


def _dt_control(hydro):
    c = hydro.dt_control
    if c is None:
        return None
    from .state import G
    name, k, i = c
    off = 0 if hydro.lag is not None else G  # the moving mesh's indices have no ghosts
    return {"control": name, "cell": [int(k) - off, int(i) - off]}  # interior [j, i]
