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

from .scene import SceneError

METHODS = ("grid", "pic", "mpm")
AVAILABLE_METHODS = METHODS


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
        return 0
    for name in cases.list_cases():
        print(f"{name:10s} {cases.describe(cases.load_case(name))}")
    return 0


def cmd_run(args):
    from . import cases, io
    from .checks import invariants
    from .runner import CHECKPOINT, run
    sets = cases.parse_sets(args.set)
    if args.restart:
        out = Path(args.restart)
        ck = out / CHECKPOINT
        if not ck.exists():
            raise SceneError(f"--restart: no checkpoint in {out}")
        _, meta = io.load_checkpoint(ck)
        mod = cases.load_case(meta["case"])
        params = dict(meta["params"])
        for k, v in sets.items():
            if k not in mod.PARAMS:
                raise SceneError(f"--set {k}: unknown parameter, allowed one of "
                                 f"{', '.join(mod.PARAMS)}")
            if k != "t_end":
                raise SceneError(f"--set {k}: only t_end can change on a restart")
            params[k] = mod.PARAMS[k].parse(k, v)
        case_name, method = meta["case"], meta["method"]
    else:
        if args.case is None:
            raise SceneError("run: give a CASE (see `mmpc cases`) or --restart DIR")
        mod = cases.load_case(args.case)
        params = cases.resolve_params(mod, sets)
        case_name = Path(args.case).stem
        method = args.method or getattr(mod, "METHOD", "grid")
        out = Path(args.out) if args.out else Path("runs") / case_name
    if method not in AVAILABLE_METHODS:
        raise SceneError(f"--method: {method!r} is not available yet, allowed one of "
                         f"{', '.join(AVAILABLE_METHODS)}")
    coverage = args.particles if not args.restart else meta.get("coverage")
    scene = cases.build(mod, params, method, coverage)
    if args.explain:
        from .driver import Hydro, resolve_effects
        gas, why = resolve_effects(scene)
        print(f"# gas dynamics {'on' if gas else 'off'} ({why})")
        for name in Hydro.stage_names(scene):
            print(name)
        return 0
    res = run(scene, out, method=method, max_steps=args.max_steps, restart=bool(args.restart),
              progress=not args.quiet, analyse=getattr(mod, "analyse", None), case=case_name,
              monitor=mod.monitor() if hasattr(mod, "monitor") else None,
              on_step=invariants if args.check else None)
    if not args.quiet:
        s = res.summary
        state = "complete" if s["complete"] else "interrupted (checkpoint written)"
        if s.get("stopped_by"):
            state = f"stopped by {s['stopped_by']} (checkpoint written; --restart {out})"
        print(f"{case_name}: t = {s['t']:.6g}, {s['steps']} steps, {s['wall_s']:.2f} s, {state}")
        if s["errors"]:
            print("errors: " + json.dumps(s["errors"]))
        print(f"output: {out}")
    # stopped by a signal: the shell's convention, 128 + the signal's number
    stopped = res.summary.get("stopped_by")
    return 128 + int(getattr(signal, stopped)) if stopped else 0


def cmd_render(args):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from postproc.render import render_raster
    out = render_raster(args.dir, field=args.field, particles=args.particles, out=args.out)
    print(out)
    return 0


def cmd_export(args):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from postproc.export import export
    for f in export(args.dir, args.format, args.out):
        print(f)
    return 0


def cmd_study(args):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from postproc.study import study
    out = study(args.out, quick=args.quick, progress=None if args.quiet else print)
    print(out / "table.md")
    return 0


def cmd_figures(args):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from postproc.figures import figures
    print(figures(args.out, quick=args.quick))
    return 0


def main(argv=None):
    p = _Parser(prog="mmpc", description="2D multi-material Lagrange-remap gas dynamics (MPM).")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    c = sub.add_parser("cases", help="list the cases")
    c.add_argument("--params", metavar="CASE", help="print a case's parameters")
    c.set_defaults(fn=cmd_cases)
    r = sub.add_parser("run", help="run a case")
    r.add_argument("case", nargs="?", help="case name or path to a case script")
    r.add_argument("--out", help="run folder (default runs/CASE)")
    r.add_argument("--method", choices=METHODS)
    r.add_argument("--particles", choices=("all", "band"))
    r.add_argument("--set", action="append", metavar="KEY=VALUE", default=[])
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--explain", action="store_true", help="print the stages and exit")
    r.add_argument("--max-steps", type=int, help="stop after N steps, leaving a checkpoint")
    r.add_argument("--restart", metavar="DIR", help="continue the run in DIR")
    r.add_argument("--threads", type=int,
                   help="threads for the line-parallel sweeps (default: MMPC_THREADS, else 1); "
                        "the results do not depend on it")
    r.add_argument("--check", action="store_true",
                   help="check the invariants (finite, fractions sum to 1, ...) every step")
    r.set_defaults(fn=cmd_run)
    d = sub.add_parser("render", help="PNG of the last snapshot of a run")
    d.add_argument("dir")
    d.add_argument("--field", default="density")
    d.add_argument("--particles", action="store_true")
    d.add_argument("--out")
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
        from .driver import MAX_THREADS
        if not 1 <= args.threads <= MAX_THREADS:
            return _fail(f"--threads: got {args.threads}, allowed [1, {MAX_THREADS}]")
        os.environ["MMPC_THREADS"] = str(args.threads)
    try:
        return args.fn(args)
    except SceneError as e:
        return _fail(str(e))
    except FloatingPointError as e:  # an invariant or the time step broke: say where, status 1
        sys.stderr.write(f"mmpc: run failed: {e}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
