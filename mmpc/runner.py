"""mmpc.run: the controller of a run: start (or restore a checkpoint), advance to the next
output time, write the snapshot and a checkpoint, and at the end the summary."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import io
from .solver import Solver
from .io import folder
from .results import (Output, Result, Snapshot, cell_pressure, fields_of,  # noqa: F401
                      particles_of, provenance, summary, totals)
from .scene import Scene, SceneError

CHECKPOINT = "checkpoint.npz"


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


def _save_checkpoint(out, solver, n_out, wall, writer, totals0, n_initial, scene, case, method,
                     script=None):
    """The run's checkpoint (Solver.checkpoint: state | store | mesh) and the run's metadata,
    atomically: a crash while writing leaves the previous checkpoint whole."""
    s, part = solver.state, solver.part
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
    io.save_checkpoint(out / CHECKPOINT, solver.checkpoint(), meta)


def _restore(scene, out, threads):
    """The run a folder's checkpoint holds (older schemas kept their books in the metadata)."""
    for tmp in out.glob(".*.tmp*"):  # half-written files of a killed run (io.atomic_path)
        tmp.unlink()
    arrays, meta = folder.read_checkpoint(out)
    if "_schema" not in arrays:  # schema 1
        arrays = dict(arrays, _step=meta["step"], _mass_out_m=np.array(meta["mass_out_m"]),
                      _n_max=meta["particles"]["max"], _next_id=meta.get("next_id", 0))
        arrays.setdefault("_ke_floor", 0.0)
    return Solver.from_checkpoint(scene, arrays, threads=threads), meta


def env_threads() -> int:
    """MMPC_THREADS (`mmpc run --threads N` sets it), else 1."""
    import os
    from .solver import MAX_THREADS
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
    on_step(solver): called after every step (debug invariants).
    monitor: a case's per-step diagnostic, called as monitor(solver) after every step (and once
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
    made = not out.exists()
    if not restart:
        folder.run_folder(out, overwrite=True)  # creatable and writable: one line if not
    try:
        with folder.lock(out):
            if overwrite and not restart:
                folder.clear_run_files(out)
            return _run(scene, out, method, max_steps, restart, progress, analyse, on_step,
                        case, monitor, on_output, script, command, threads)
    except SceneError:
        # a scene refused while the run was built: a folder made for it goes again
        if made and {p.name for p in out.iterdir()} <= {folder.LOCK}:
            (out / folder.LOCK).unlink(missing_ok=True)
            out.rmdir()
        raise


@dataclass
class _Start:
    """What the controller continues from: the step object, the outputs written so far, the
    initial totals and particle count, the wall time before this process."""
    solver: Solver
    writer: Optional[Output]
    n_out: int
    totals0: tuple
    n_initial: int
    wall_before: float


def _start(scene, out, restart, threads, on_output) -> _Start:
    outputs = scene.control.output_times()
    if restart:
        solver, meta = _restore(scene, out, threads)
        # outputs already passed (the same as the saved count unless t_end changed)
        n_out = sum(1 for o in outputs if o <= solver.state.t)
        return _Start(solver, Output(out, meta["entries"]), n_out,
                      (meta["mass0"], meta["energy0"], meta["materials0"]),
                      meta["particles"]["initial"], meta["wall_s"])
    solver = Solver(scene, threads=threads)
    writer = None
    if out is not None:
        writer = Output(out)
        writer.write(solver.state, scene, solver.part, solver.moving_mesh)
    if on_output is not None:
        on_output(Snapshot(solver.state.t, solver))
    n = solver.part.n if solver.part is not None else 0
    return _Start(solver, writer, 0, totals(solver), n, 0.0)


def _advance(solver, target, budget, stop, after_step):
    """Steps until t lands on target (True), or the step budget (a one-element list) runs out
    or a signal arrives first (False)."""
    s = solver.state
    while True:
        dt = solver.choose_dt(target)
        if not (dt > 0 and math.isfinite(dt)):
            raise FloatingPointError(f"time step {dt!r} at t = {s.t}, step {s.step}")
        t_before = s.t
        solver.step(dt)
        if t_before + dt >= target or dt == target - t_before:
            s.t = target  # land exactly on the output time
        budget[0] -= 1
        if not (math.isfinite(float(np.sum(s.rho))) and math.isfinite(float(np.sum(s.e)))):
            # cheap guard (two sums a step): never report a run of NaN as complete
            raise FloatingPointError(f"density or energy not finite at t = {s.t:.6g}, "
                                     f"step {s.step} (run with --check to find the first "
                                     f"bad cell)")
        after_step(solver, dt, t_before)
        if s.t == target:
            return True
        if budget[0] <= 0 or stop["signal"] is not None:
            return False


def _progress_bar(progress, scene, solver):
    """A tqdm bar on a terminal, else None; returns (bar, update)."""
    if not (progress and sys.stderr.isatty()):
        return None, lambda solver, dt, t_before: None
    from tqdm import tqdm
    bar = tqdm(total=scene.control.t_end, initial=solver.state.t, unit="t", file=sys.stderr,
               bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}]{postfix}")

    def update(solver, dt, t_before):
        s = solver.state
        bar.update(s.t - t_before)
        npart = f" particles={solver.part.n}" if solver.part is not None else ""
        bar.set_postfix_str(f"step={s.step} dt={dt:.3g}{npart}", refresh=False)
    return bar, update


def _run(scene, out, method, max_steps, restart, progress, analyse, on_step, case, monitor,
         on_output, script, command, threads) -> Result:
    outputs = scene.control.output_times()
    out = Path(out) if out is not None else None
    st = _start(scene, out, restart, threads, on_output)
    solver, writer, n_out = st.solver, st.writer, st.n_out
    if monitor is not None:
        monitor(solver)
    bar, show = _progress_bar(progress, scene, solver)

    def after_step(solver, dt, t_before):
        if on_step is not None:
            on_step(solver)
        if monitor is not None:
            monitor(solver)
        show(solver, dt, t_before)

    budget = [max_steps if max_steps is not None else scene.control.max_steps]
    t0 = time.perf_counter()
    interrupted, stopped_by = False, None
    with _stop_on_signals() as stop:
        while n_out < len(outputs):
            if _advance(solver, outputs[n_out], budget, stop, after_step):
                n_out += 1
                if on_output is not None:
                    on_output(Snapshot(solver.state.t, solver))
                if writer is not None:
                    writer.write(solver.state, scene, solver.part, solver.moving_mesh)
                    # with every snapshot a checkpoint: a run killed later restarts from here
                    if n_out < len(outputs):
                        _save_checkpoint(out, solver, n_out,
                                         time.perf_counter() - t0 + st.wall_before, writer,
                                         st.totals0, st.n_initial, scene, case, method, script)
            if n_out < len(outputs) and (budget[0] <= 0 or stop["signal"] is not None):
                interrupted = True
                if budget[0] > 0:
                    stopped_by = signal.Signals(stop["signal"]).name
                break
    wall = time.perf_counter() - t0 + st.wall_before
    if bar is not None:
        bar.close()
    summ = summary(solver, scene, method=method, case=case, wall=wall, interrupted=interrupted,
                   totals0=st.totals0, n_initial=st.n_initial, analyse=analyse, monitor=monitor,
                   command=command, stopped_by=stopped_by)
    if out is not None:
        _save_checkpoint(out, solver, n_out, wall, writer, st.totals0, st.n_initial, scene, case,
                         method, script)
        io.write_json(out / "summary.json", summ)
    return Result(solver.state, summ, solver)
