"""mmpc.run: the controller of a run: start (or restore a checkpoint), advance to the next
output time, write the snapshot and a checkpoint, and at the end the summary."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from . import io, parallel
from .solver import Solver
from .io import folder
from .parallel.particles import gathered as pgathered, total as ptotal
from .results import Output, Result, Snapshot, end_measures, summary, totals
from .scene import Scene, SceneError, with_method

CHECKPOINT = "checkpoint.npz"
PIECE_KEYS = ("step", "ranks", "layout", "pieces")  # of a parallel checkpoint's manifest
# a run whose first stable time step says it needs more steps than this is refused before it
# starts (`mmpc run --long-run`, run(long_run=True): run it all the same); 1e7 steps is days
# on this machine for the smallest grids
STEP_LIMIT = 1e7


def _restore(scene, out, threads, ranks=None):
    """The run a folder's checkpoint holds (older schemas kept their books in the metadata)
    and its metadata. A parallel run's pieces: on the decomposition that wrote them each rank
    reads its own; on another (N, or px x py) every rank reads them one by one and keeps the
    part of each that falls in its own block (one process: the whole grid)."""
    if parallel.is_root():  # half-written files of a killed run (io.atomic_path)
        for tmp in [*out.glob(".*.tmp*"), *out.glob("grid_*/.*.tmp*")]:
            tmp.unlink()
    if folder.checkpoint_kind(out) == folder.MANIFEST:
        man = folder.read_manifest(out)
        w = parallel.world()
        px, py = parallel.layout(scene, w.size, ranks)
        if w.size > 1 and (w.size, [px, py]) == (man["ranks"], list(man["layout"])):
            mine = {}  # (a damaged piece is every rank's refusal: none is left waiting)
            parallel.each(lambda: mine.update(arrays=folder.read_piece(out, man, w.rank)))
            arrays = mine["arrays"]
            return Solver.from_checkpoint(scene, arrays, threads=threads, ranks=ranks,
                                          piece=True), man
        # another layout: each rank its own block out of the pieces, read one at a time
        mine = parallel.Blocks.of(scene.grid.nx, scene.grid.ny, px, py).block(w.rank)
        arrays = parallel.assemble(scene, *man["layout"],
                                   lambda r: folder.read_piece(out, man, r),
                                   block=mine if w.size > 1 else None, root=w.rank == 0)
        return Solver.from_checkpoint(scene, arrays, threads=threads, ranks=ranks,
                                      piece=w.size > 1), man
    arrays, meta = folder.read_checkpoint(out)
    if "_schema" not in arrays:  # schema 1
        arrays = dict(arrays, _step=meta["step"], _mass_out_m=np.array(meta["mass_out_m"]),
                      _n_max=meta["particles"]["max"], _next_id=meta.get("next_id", 0))
        arrays.setdefault("_ke_floor", 0.0)
    return Solver.from_checkpoint(scene, arrays, threads=threads, ranks=ranks), meta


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


def run(scene: Scene, out=None, *, method: Optional[str] = None,
        max_steps: Optional[int] = None, restart: bool = False, progress: bool = False,
        analyse: Optional[Callable] = None, on_step: Optional[Callable] = None,
        case: Optional[str] = None, monitor=None, on_output: Optional[Callable] = None,
        overwrite: bool = False, script=None, command=None,
        threads: Optional[int] = None, long_run: bool = False, ranks=None,
        gather: bool = True) -> Result:
    """Run `scene` to its t_end (or for max_steps steps) and return the final state and summary.

    out: run folder for run.pvd, snapshots, checkpoint and summary.json (None: write nothing);
    the run holds the folder's lock (a second run into it is refused); overwrite: clear the
    folder's run files first.
    method: grid, mpm or pic in place of the scene's own (Particles.method); the method on
    record (checkpoint, summary.json) is the one that runs.
    restart: continue from the checkpoint in `out` (bit for bit as if never stopped).
    analyse(state, scene) -> {"errors": {...}, "diagnostics": {...}} for the summary; if it
    raises, the summary records the failure (`analyse_failed`) and is written all the same.
    on_step(solver): called after every step (debug invariants).
    monitor: a case's per-step diagnostic, called as monitor(solver) after every step (and once
    at the start); monitor.diagnostics() is merged into the summary's diagnostics.
    on_output(snapshot): called at the start and at every output time with a Snapshot (t,
    fields(), particles()): an in-memory series.
    script, command: the case script and the command line, recorded for restarts and the
    summary (no script: the run came from a Python scene, which `mmpc run --restart` says).
    threads: of the line-parallel sweeps (the results do not depend on it); None: the
    environment's MMPC_THREADS, else 1.
    long_run: run even if the first stable time step says the run needs more than STEP_LIMIT
    steps (refused otherwise, before anything is written, as is a non-finite initial pressure
    or sound speed).
    ranks: (px, py) of a run under mpiexec (either may be None; None: chosen), mmpc/parallel;
    rank 0 holds the folder and writes the series' index, the checkpoint's manifest and
    summary.json, every rank its own pieces of the snapshots and the checkpoint; the other
    ranks return rank 0's summary.
    gather (under mpiexec): rank 0's Result holds the whole grid's state, gathered at the end
    (the other ranks' their blocks); False: every rank's Result holds its own block, and the
    analysis and the summary gather on rank 0 only the fields they read, one at a time (what
    `mmpc run` does: no rank holds the whole grid's state).
    """
    if not isinstance(scene, Scene):
        hint = (f" (a case by name or script: mmpc.run_case({scene!r}))"
                if isinstance(scene, (str, Path)) else "")
        raise TypeError(f"mmpc.run: scene: expected an mmpc.Scene, got "
                        f"{type(scene).__name__}{hint}")
    if method is not None:
        scene = with_method(scene, method)
    r = Run(scene, Path(out) if out is not None else None,
            max_steps=max_steps if max_steps is not None else scene.control.max_steps,
            progress=progress, analyse=analyse, on_step=on_step, case=case, monitor=monitor,
            on_output=on_output, script=script, command=command,
            threads=env_threads() if threads is None else threads, long_run=long_run,
            ranks=ranks, gather=gather)
    if out is None:
        return r.go(restart)
    if not parallel.is_root():  # rank 0's folder checks are every rank's
        parallel.wait_for_root()
        return r.go(restart)
    made = not r.out.exists()
    parallel.root_begin()
    try:
        if not restart:
            folder.run_folder(r.out, overwrite=True)  # creatable and writable: one line if not
        with folder.lock(r.out):
            parallel.root_ready()
            if overwrite and not restart:
                folder.clear_run_files(r.out)
            return r.go(restart)
    except SceneError as e:
        parallel.root_failed(str(e))  # refused before the others went on: they stop too
        # a scene refused while the run was built: a folder made for it goes again
        if made and {p.name for p in r.out.iterdir()} <= {folder.LOCK}:
            (r.out / folder.LOCK).unlink(missing_ok=True)
            r.out.rmdir()
        raise


@dataclass
class Run:
    """One run in progress (the controller, as PyClaw's Controller): what it was asked
    (scene, folder, callbacks, step budget), what it continues from (the solver, the outputs
    written, the initial totals and particle count, the wall time before this process) and
    how it stands (steps left, a signal received)."""
    scene: Scene
    out: Optional[Path]
    max_steps: int
    progress: bool = False
    analyse: Optional[Callable] = None
    on_step: Optional[Callable] = None
    case: Optional[str] = None
    monitor: Any = None
    on_output: Optional[Callable] = None
    script: Any = None
    command: Any = None
    threads: int = 1
    long_run: bool = False
    ranks: Any = None
    gather: bool = True
    solver: Optional[Solver] = field(default=None, repr=False)
    writer: Optional[Output] = None
    n_out: int = 0
    totals0: tuple = ()
    n_initial: int = 0
    wall_before: float = 0.0
    signal: Optional[int] = None  # SIGINT / SIGTERM received (the run stops after the step)
    # N > 1 ranks: the pieces of the checkpoint in place ({step, ranks, layout, pieces})
    pieces: Optional[dict] = None

    def start(self, restart: bool):
        """A new run (painted, seeded, its first snapshot written) or the folder's checkpoint."""
        scene = self.scene
        if restart:
            self.solver, meta = _restore(scene, self.out, self.threads, self.ranks)
            # outputs already passed (the same as the saved count unless t_end changed)
            self.n_out = sum(1 for o in scene.control.output_times() if o <= self.solver.state.t)
            for entry in meta["entries"]:  # the series the restart extends must be whole
                for name in entry[1:]:
                    for f in io.snapshot_files(self.out / name) if name else ():
                        if not f.is_file():
                            raise SceneError(f"--restart: the snapshot {f} of the run's "
                                             f"series is missing (run.pvd would list it); "
                                             f"put it back, or rerun without --restart")
            self.writer = Output(self.out, meta["entries"], self.solver.domain)
            if "pieces" in meta:  # the parallel checkpoint in place (save_checkpoint)
                self.pieces = {k: meta[k] for k in PIECE_KEYS}
            self.totals0 = (meta["mass0"], meta["energy0"], meta["materials0"])
            self.n_initial, self.wall_before = meta["particles"]["initial"], meta["wall_s"]
            self.check_start()
            return
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow: check_start says it
            self.solver = solver = Solver(scene, threads=self.threads, ranks=self.ranks)
        self.check_start()  # before anything is written
        if self.out is not None:
            self.writer = Output(self.out, domain=solver.domain)
            self.write()
        self.output()
        self.totals0 = totals(solver, solver.domain.cell_sum)  # (collective)
        self.n_initial = ptotal(solver) if solver.part is not None else 0  # (collective)

    def check_start(self):
        """Refuse (SceneError, one line) a start the steps cannot go on from: a pressure or
        sound speed that is not finite (an EOS's constants that overflow), a stable time step
        that is not positive, or one that says the run needs more than STEP_LIMIT steps
        (unless long_run, or a step budget below the limit). The stable dt is the one the first step
        computes again (the same numbers from the same state)."""
        solver, scene = self.solver, self.scene
        s = solver.state
        with np.errstate(all="ignore"):
            dt = solver._stable_dt()
        if solver.gas:  # on the whole grid (under mpiexec every block's, said on every rank)
            msg = _not_finite(solver.domain.each(lambda: _bad_cells(s, scene)), scene)
            if msg:
                raise SceneError(msg)
        if not (dt > 0 and math.isfinite(dt)):
            raise SceneError(f"the initial stable time step is {dt!r} (the sound speed or the "
                             f"velocity is out of range): check the equation of state's "
                             f"constants and the regions' states")
        need = (scene.control.t_end - s.t) / dt
        # (the default step budget, Control.max_steps, is the limit itself: a run that would
        # stop there unfinished after days is refused too; --max-steps below it is meant)
        if need > STEP_LIMIT and self.max_steps >= STEP_LIMIT and not self.long_run:
            raise SceneError(f"the run needs about {need:.3g} steps (t_end - t = "
                             f"{scene.control.t_end - s.t:.6g} over the first stable time step "
                             f"{dt:.3g}), above the limit of {STEP_LIMIT:.0e}: a smaller t_end "
                             f"or a larger cfl, or --long-run if it is meant")

    def advance(self, target, after_step) -> bool:
        """Steps until t lands on target (True), or the step budget runs out or a signal
        arrives first (False)."""
        solver = self.solver
        s = solver.state
        while True:
            dt = solver.choose_dt(target)
            if not (dt > 0 and math.isfinite(dt)):
                raise FloatingPointError(f"time step {dt!r} at t = {s.t}, step {s.step}")
            t_before = s.t
            solver.step(dt)
            if t_before + dt >= target or dt == target - t_before:
                s.t = target  # land exactly on the output time
            self.max_steps -= 1
            if not solver.domain.all(math.isfinite(float(np.sum(s.rho)))
                                     and math.isfinite(float(np.sum(s.e)))):
                # cheap guard (two sums a step): never report a run of NaN as complete
                raise FloatingPointError(f"density or energy not finite at t = {s.t:.6g}, "
                                         f"step {s.step} (run with --check to find the first "
                                         f"bad cell)")
            after_step(solver, dt, t_before)
            if s.t == target:
                return True
            if self.max_steps <= 0 or self.signal is not None:
                return False

    def save_checkpoint(self, wall):
        """The run's checkpoint (Solver.checkpoint: state | store | mesh) and the run's
        metadata, atomically: a crash while writing leaves the previous checkpoint whole.
        Under N > 1 ranks (collective): each rank's block in a piece of its own, then rank 0's
        manifest naming them (save_pieces)."""
        solver, scene = self.solver, self.scene
        s, part = solver.state, solver.part
        mass0, energy0, mat0 = self.totals0
        pcount = {"initial": self.n_initial, "final": ptotal(solver) if part else 0,
                  "max": s.books.n_max if part else 0}
        meta = {"step": s.step, "n_out": self.n_out, "mass0": mass0, "energy0": energy0,
                "materials0": mat0, "particles": pcount, "wall_s": wall,
                "entries": self.writer.entries, "case": self.case or scene.name,
                "method": scene.method, "params": dict(scene.params),
                "coverage": scene.particles.coverage if part is not None else None}
        if self.script is not None:  # a restart rebuilds the case from this script, if unchanged
            from .cases import script_hash
            meta.update(script=str(Path(self.script).resolve()),
                        script_sha256=script_hash(self.script))
        else:
            meta["python_scene"] = True  # no script to rebuild it from (mmpc run --restart says)
        if not solver.domain.whole:
            return self.save_pieces(meta)
        io.save_checkpoint(self.out / CHECKPOINT, solver.checkpoint(), meta)
        folder.drop_manifest(self.out)  # (an earlier parallel stint's: older)

    def save_pieces(self, meta):
        """N > 1 ranks: every rank its block's arrays (ghosts included: what the restore on
        this decomposition needs) in checkpoint_SSSSSSSS_R.npz, then, once every piece is
        complete, rank 0 the manifest (checkpoint.json: the metadata, step, t, the ranks and
        their layout, each piece's file, size and sha256), which replaces the previous one;
        the previous pieces go only after it (io.folder.write_manifest). A checkpoint at the
        step of the one in place (a run stopped at an output) keeps its pieces: the state is
        theirs."""
        d, s = self.solver.domain, self.solver.state
        if self.pieces is None or self.pieces["step"] != s.step:
            name = folder.piece_name(s.step, d.rank)
            own = {"rank": d.rank, "step": s.step, "ranks": d.size, "layout": [d.px, d.py],
                   "block": list(d.block)}
            every = d.each(lambda: dict(rank=d.rank, file=name, block=list(d.block),
                                        **io.save_piece(self.out / name,
                                                        self.solver.piece(), own)))
            self.pieces = {"step": s.step, "ranks": d.size, "layout": [d.px, d.py],
                           "pieces": every}
        man = dict(meta, t=s.t, **self.pieces)
        d.each(lambda: folder.write_manifest(self.out, man) if d.root else None)

    @contextmanager
    def _signals(self):
        """SIGINT / SIGTERM set self.signal instead of raising: the run ends after the step in
        progress (a signal in the middle of a step would leave a half-updated state) and
        checkpoints."""
        old = {}
        if threading.current_thread() is threading.main_thread():
            def handler(signum, frame):
                self.signal = signum
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, handler)
        try:
            yield
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)

    def go(self, restart: bool) -> Result:
        """Start (or restore), advance output time by output time, write, summarise."""
        scene = self.scene
        outputs = scene.control.output_times()
        self.start(restart)
        solver = self.solver
        if self.monitor is not None:
            solver.domain.on_root(solver, self.monitor, lazy=True)
        bar, show = _progress_bar(self.progress, scene, solver)

        def after_step(solver, dt, t_before):
            if self.on_step is not None:
                self.on_step(solver)
            if self.monitor is not None:
                solver.domain.on_root(solver, self.monitor, lazy=True)
            show(solver, dt, t_before)

        t0 = time.perf_counter()
        if self.out is not None and not restart:
            # a checkpoint from the start: a run that breaks in its first steps keeps one
            self.save_checkpoint(0.0)
        interrupted, stopped_by = False, None
        try:
            with self._signals():
                interrupted, stopped_by = self._loop(outputs, after_step, t0)
        except (OSError, SceneError):  # the disk, a folder: said by the caller
            raise
        except Exception as e:  # a break in the middle of the run: one line, files kept
            raise self._broke(e, time.perf_counter() - t0 + self.wall_before, bar) from e
        wall = time.perf_counter() - t0 + self.wall_before
        if bar is not None:
            bar.close()
        if self.out is not None:
            self.save_checkpoint(wall)
        d = solver.domain
        if not d.whole:  # (the steps are over: the work arrays go before the grid gathers)
            solver.ws = None
        measures = end_measures(solver)  # (collective)

        def summed(run):
            return summary(run, scene, case=self.case, wall=wall, interrupted=interrupted,
                           totals0=self.totals0, n_initial=self.n_initial, analyse=self.analyse,
                           monitor=self.monitor, command=self.command, stopped_by=stopped_by,
                           measures=measures)
        if self.gather:
            whole = d.view(solver)  # the whole grid's state on rank 0, gathered once
            summ = summed(whole) if whole is not None else None
        else:  # rank 0 gathers the fields the summary and the analysis read, as they read them
            whole, summ = None, d.analysed(solver, summed)
        if not d.whole:
            summ = d.cart.bcast(summ, root=0)
        if self.out is not None and d.root:
            io.write_json(self.out / "summary.json", summ)
        return Result(whole.state, summ, whole) if whole is not None else \
            Result(solver.state, summ, solver)

    def write(self):
        """The snapshot: one process's of the whole grid; under N > 1 ranks each rank's piece
        of its block, and rank 0's index and the run's particles (collective)."""
        solver = self.solver
        if not solver.domain.whole:
            part = pgathered(solver) if solver.part is not None else None
            self.writer.write(solver.state, self.scene, part, particles=part is not None)
            return
        self.writer.write(solver.state, self.scene, solver.part, solver.moving_mesh)

    def output(self):
        """on_output's Snapshot of the whole run, on rank 0 (collective)."""
        if self.on_output is not None:
            self.solver.domain.on_root(
                self.solver, lambda v: self.on_output(Snapshot(v.state.t, v)))

    def _loop(self, outputs, after_step, t0):
        """Advance output time by output time; returns (interrupted, stopped_by)."""
        interrupted, stopped_by = False, None
        while self.n_out < len(outputs):
            if self.advance(outputs[self.n_out], after_step):
                self.n_out += 1
                self.output()
                if self.writer is not None:
                    self.write()
                    # with every snapshot a checkpoint: a run killed later restarts here
                    if self.n_out < len(outputs):
                        self.save_checkpoint(time.perf_counter() - t0 + self.wall_before)
            if self.n_out < len(outputs) and (self.max_steps <= 0
                                              or self.signal is not None):
                interrupted = True
                if self.max_steps > 0:
                    stopped_by = signal.Signals(self.signal).name
                break
        return interrupted, stopped_by

    def _broke(self, e: Exception, wall: float, bar) -> Exception:
        """The exception a run that broke in its middle raises: one line saying what broke,
        when, and what is kept. The last checkpoint (the start's or the last output's) is left
        as it was; summary.json records the failure (`failed`) at the state the run stopped
        in."""
        if bar is not None:
            bar.close()
        s = self.solver.state
        what = str(e) if isinstance(e, FloatingPointError) else \
            f"{type(e).__name__}: {e}{_origin(e)}"
        when = "" if f"step {s.step}" in what else f" (in step {s.step}, from t = {s.t:.6g})"
        msg = what + when
        if self.out is not None:
            kept = _checkpoint_time(self.out)
            msg += (f"; the checkpoint in {self.out} holds t = {kept:.6g}, summary.json records "
                    f"the failure" if kept is not None else "")
            try:
                summ = summary(self.solver, self.scene, case=self.case, wall=wall,
                               interrupted=True, totals0=self.totals0,
                               n_initial=self.n_initial, monitor=self.monitor,
                               command=self.command)
            except Exception:  # the state is too broken to sum up: what is known
                summ = {"case": self.case or self.scene.name, "method": self.scene.method,
                        "t_end": self.scene.control.t_end, "t": s.t, "steps": s.step,
                        "complete": False}
            summ["failed"] = what + when
            try:
                if self.solver.domain.root:  # (under mpiexec: the breaking rank's own state)
                    io.write_json(self.out / "summary.json", summ)
            except OSError:
                pass
        cls = FloatingPointError if isinstance(e, FloatingPointError) else RunBroke
        return cls(msg)


def _bad_cells(s, scene):
    """For the initial pressure and sound speed: (the cells of s's block where it is not
    finite, the first of them in row order as (k, i) in the whole grid's indices with the
    materials there), the first None where there is none."""
    I = s.geom.interior
    k0, i0 = s.geom.origin
    out = []
    for a in (s.p, s.cs):
        bad = ~np.isfinite(a[I])
        n = int(bad.sum())
        if not n:
            out.append((0, None))
            continue
        k, i = (int(v[0]) for v in np.nonzero(bad))
        here = [m.name for j, m in enumerate(scene.materials) if s.vf[j][I][k, i] > 0]
        out.append((n, (k + k0, i + i0, here)))
    return out


def _not_finite(blocks, scene):
    """The line naming the first cell whose initial pressure or sound speed is not finite, or
    None; blocks: every block's _bad_cells (one process: the grid's)."""
    for j, name in enumerate(("pressure", "sound speed")):
        n = sum(b[j][0] for b in blocks)
        if n:
            k, i, here = min(b[j][1] for b in blocks if b[j][0])
            return (f"the initial {name} is not finite in {n} of "
                    f"{scene.grid.nx * scene.grid.ny} cells (cell ({i}, {k}), material "
                    f"{', '.join(here)}): check the equation of state's constants and the "
                    f"region's rho and e")
    return None


class RunBroke(RuntimeError):
    """A run that broke in its middle on an error that is not a non-finite number (a scene's
    velocity function that raises at a later time, ...): one line, the checkpoint kept."""


def _origin(e: Exception) -> str:
    """Where in the user's code (a case script, a notebook) an exception was raised: the
    innermost frame outside mmpc and the libraries, as ' in FILE:LINE (NAME)'."""
    import os
    import traceback
    pkg = str(Path(__file__).resolve().parent) + os.sep
    lib = os.sep + "site-packages" + os.sep
    for fr in reversed(traceback.extract_tb(e.__traceback__)):
        f = str(Path(fr.filename).resolve()) if not fr.filename.startswith("<") else fr.filename
        if not f.startswith(pkg) and lib not in f and "/lib/python" not in f:
            return f" in {fr.filename}:{fr.lineno} ({fr.name})"
    return ""


def _checkpoint_time(out: Path):
    return folder.checkpoint_time(out)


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
        # (the run's count, every rank's, from the step's particles_count stage)
        npart = (f" particles={getattr(solver, 'n_particles', solver.part.n)}"
                 if solver.part is not None else "")
        bar.set_postfix_str(f"step={s.step} dt={dt:.3g}{npart}", refresh=False)
    return bar, update
