"""The `mmpc` command (README.md, "The two commands"): cases, run, render.

Any bad input is one line on stderr and exit status 2, before anything runs.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

from . import _interrupted_while_importing

try:
    from .scene import SceneError

    from .cases import COVERAGES, METHODS
except KeyboardInterrupt:
    _interrupted_while_importing()
    raise


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2
        sys.stderr.write(f"mmpc: {message}\n")
        raise SystemExit(2)


def _fail(msg):
    sys.stderr.write(f"mmpc: {msg}\n")
    return 2


def cmd_cases(args):
    from . import cases
    if args.params:
        mod = cases.load_case(args.params)
        print(f"{args.params}: {cases.describe(mod)}")
        for k, p in mod.PARAMS.items():
            extra = f" (one of {', '.join(map(str, p.choices))})" if p.choices else ""
            print(f"  {k} = {p.default!r}  {p.help}{extra}")
        generic = {k: p for k, p in cases.GENERIC.items() if k not in mod.PARAMS}
        if generic:
            print("every case also takes:")
            for k, p in generic.items():
                print(f"  {k} = {p.default!r}  {p.help}")
        return 0
    for name in cases.list_cases():
        print(f"{name:10s} {cases.describe(cases.load_case(name))}")
    return 0


def cmd_run(args):
    from . import cases, parallel
    from .io import folder
    from .budget import check_budget
    from .checks import particle_invariants
    from .runner import env_threads, run
    sets = cases.parse_sets(args.set)
    if args.restart:
        for flag, given in (("CASE", args.case), ("--method", args.method),
                            ("--particles", args.particles), ("--out", args.out),
                            ("--overwrite", args.overwrite or None)):
            if given is not None:
                raise SceneError(f"--restart: {flag} cannot be given (a restart continues the "
                                 f"run recorded in {args.restart} as it was set up)")
        out = parallel.root_decides(lambda: folder.run_folder(args.restart, restart=True))
        t, meta = folder.read_meta(out)
        case = cases.restart_case(meta, t, sets, where=out)
    else:
        if args.case is None:
            raise SceneError("run: give a CASE (see `mmpc cases`) or --restart DIR")
        case = cases.prepare(args.case, sets, args.method, args.particles)
        out = args.out if args.out is not None else Path("runs") / case.name
        if not args.explain:
            out = parallel.root_decides(
                lambda: folder.run_folder(out, overwrite=args.overwrite, dry=True))
    scene = case.scene
    if args.explain:
        from .solver import Solver, resolve_effects
        gas, why = resolve_effects(scene)
        print(f"# gas dynamics {'on' if gas else 'off'} ({why})")
        for line in Solver.explain(scene):
            print(line)
        return 0
    check_budget(scene, out)
    try:
        res = run(scene, out, method=case.method, max_steps=args.max_steps,
                  restart=bool(args.restart), progress=not args.quiet, analyse=case.analyse(),
                  case=case.name, monitor=case.monitor(), overwrite=args.overwrite,
                  on_step=particle_invariants if args.check else None,
                  script=case.path, command=["mmpc"] + list(sys.argv[1:]),
                  threads=args.threads if args.threads is not None else env_threads(),
                  long_run=args.long_run, ranks=(args.ranks_x, args.ranks_y),
                  gather=False)
    except OSError as e:  # disk full, a folder removed under the run: say what is intact
        raise RunFailed(_write_failure(e, Path(out))) from None
    case_name = case.name
    if not args.quiet:
        s = res.summary
        state = "complete" if s["complete"] else "interrupted (checkpoint written)"
        if s.get("stopped_by"):
            state = f"stopped by {s['stopped_by']} (checkpoint written; --restart {out})"
        if s.get("analyse_failed"):
            state += ", but its analysis failed (no errors against the exact solution)"
        print(f"{case_name}: t = {s['t']:.6g}, {s['steps']} steps, {s['wall_s']:.2f} s, {state}")
        if s["errors"]:
            print("errors: " + json.dumps(s["errors"]))
        print(f"output: {out}")
    # stopped by a signal: the shell's convention, 128 + the signal's number
    stopped = res.summary.get("stopped_by")
    if stopped:
        return 128 + int(getattr(signal, stopped))
    if res.summary.get("analyse_failed"):  # docs/decisions.md: the run's files whole, status 1
        sys.stderr.write(f"mmpc: analysis failed: {res.summary['analyse_failed']}; the run "
                         f"is complete and its files are written ({out}/summary.json records "
                         f"analyse_failed)\n")
        return 1
    return 0


class RunFailed(Exception):
    """A run that stopped on an error of its environment (status 1, one line)."""


def _write_failure(e: OSError, out: Path) -> str:
    import errno
    from .io import folder
    what = "disk full" if e.errno in (errno.ENOSPC, errno.EDQUOT) else (e.strerror or str(e))
    where = f" writing {e.filename}" if e.filename else ""
    t = folder.checkpoint_time(out)
    keep = (f"the checkpoint holds t = {t:.6g}; make room, then `mmpc run --restart {out}`"
            if t is not None else "no checkpoint was written yet; make room and run again")
    return (f"run failed: {what}{where}: the files in {out} are whole (each is written "
            f"aside and moved into place); {keep}")


def cmd_render(args):
    from .postproc.render import render_raster
    out = render_raster(args.dir, field=args.field, particles=args.particles, out=args.out,
                        window=args.window if args.window is not None else "auto")
    print(out)
    return 0


def cmd_export(args):
    from .postproc.export import export
    for f in export(args.dir, args.format, args.out):
        print(f)
    return 0


def cmd_study(args):
    from .postproc.study import study
    out = study(args.out, quick=args.quick, progress=None if args.quiet else print)
    print(out / "table.md")
    return 0


def cmd_figures(args):
    from .postproc.figures import figures
    print(figures(args.out, quick=args.quick))
    return 0


def main(argv=None):
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C outside a run's steps (imports, painting): one line
        sys.stderr.write("mmpc: interrupted\n")
        return 130


def _main(argv):
    from . import parallel
    parallel.quiet_others()  # under mpiexec rank 0 alone speaks (every rank decides the same)
    p = _Parser(prog="mmpc", description="2D multi-material Lagrange-remap gas dynamics (MPM).")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    c = sub.add_parser("cases", help="list the cases")
    c.add_argument("--params", metavar="CASE", help="print a case's parameters")
    c.set_defaults(fn=cmd_cases)
    r = sub.add_parser("run", help="run a case")
    r.add_argument("case", nargs="?", help="case name or path to a case script")
    r.add_argument("--out", help="run folder (default runs/CASE)")
    r.add_argument("--method", choices=METHODS)
    r.add_argument("--particles", choices=COVERAGES)
    r.add_argument("--overwrite", action="store_true",
                   help="clear another run's files from --out first (else such a folder is "
                        "refused)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", default=[])
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--explain", action="store_true", help="print the stages and exit")
    r.add_argument("--max-steps", type=int, help="stop after N steps, leaving a checkpoint")
    r.add_argument("--restart", metavar="DIR", help="continue the run in DIR")
    r.add_argument("--threads", type=int,
                   help="threads for the line-parallel sweeps (default: MMPC_THREADS, else 1); "
                        "the results do not depend on it")
    r.add_argument("--long-run", action="store_true",
                   help="run although the first time step says it needs more than 1e7 steps "
                        "(refused otherwise)")
    r.add_argument("--ranks-x", type=int, metavar="PX",
                   help="under mpiexec: ranks along x (default: chosen; --ranks-x x --ranks-y "
                        "must be the processes' count)")
    r.add_argument("--ranks-y", type=int, metavar="PY", help="under mpiexec: ranks along y")
    r.add_argument("--check", action="store_true",
                   help="check the invariants (finite, fractions sum to 1, ...) every step")
    r.set_defaults(fn=cmd_run)
    d = sub.add_parser("render", help="PNG of the last snapshot of a run")
    d.add_argument("dir")
    d.add_argument("--field", default="density")
    d.add_argument("--particles", action="store_true")
    d.add_argument("--out")
    d.add_argument("--window", nargs=4, metavar=("X0", "X1", "Y0", "Y1"),
                   help="draw this part of the domain (r-z: z0 z1 r0 r1; default: the whole "
                        "domain, or where the field departs from the ambient state if that "
                        "is under a tenth of it, as the title says)")
    d.set_defaults(fn=cmd_render)
    x = sub.add_parser("export", help="the run's series as XDMF or VTU (meshio)")
    x.add_argument("dir")
    x.add_argument("--format", default="xdmf", choices=("xdmf", "vtu"))
    x.add_argument("--out")
    x.set_defaults(fn=cmd_export)
    y = sub.add_parser("study", help="error against wall time, method by method")
    y.add_argument("--quick", action="store_true", help="small matrix (CI)")
    y.add_argument("--out", default="study")
    y.add_argument("--quiet", action="store_true")
    y.set_defaults(fn=cmd_study)
    f = sub.add_parser("figures", help="run the seed problems and draw every figure")
    f.add_argument("--out", default="figures")
    f.add_argument("--quick", action="store_true", help="low resolution (minutes -> seconds)")
    f.set_defaults(fn=cmd_figures)
    args = p.parse_args(argv)
    if getattr(args, "max_steps", None) is not None and args.max_steps < 1:
        return _fail(f"--max-steps: got {args.max_steps}, allowed [1, inf)")
    if getattr(args, "threads", None) is not None:
        from .solver import MAX_THREADS
        if not 1 <= args.threads <= MAX_THREADS:
            return _fail(f"--threads: got {args.threads}, allowed [1, {MAX_THREADS}]")
    for flag in ("ranks_x", "ranks_y"):
        n = getattr(args, flag, None)
        if n is not None and n < 1:
            return _fail(f"--{flag.replace('_', '-')}: got {n}, allowed [1, inf)")
    try:
        parallel.world()  # under mpiexec: MPI (a missing mpi4py is one line)
        return args.fn(args)
    except SceneError as e:
        return _fail(str(e))
    except FloatingPointError as e:  # an invariant or the time step broke: say where, status 1
        sys.stderr.write(f"mmpc: run failed: {e}\n")
        return 1
    except RunFailed as e:
        sys.stderr.write(f"mmpc: {e}\n")
        return 1
    except BrokenPipeError:  # `mmpc cases | head -1`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as e:
        from .runner import RunBroke
        if not isinstance(e, RunBroke):
            raise
        # a scene's function failed later in the run (not a refusal): one line, status 1
        sys.stderr.write(f"mmpc: run failed: {e}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
