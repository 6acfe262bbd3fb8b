"""What skipping stages saves: the same case with gas dynamics inferred off and forced on,
timed in one run (best of `--repeat`), and the ratio; and Sod with the remap against a pure
Lagrangian run (no remap stage), per step and per run.

    .venv/bin/python bench/effects.py [--repeat 5] [--n 240]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mmpc import cases, run  # noqa: E402


def best(name, repeat, method=None, **params):
    mod = cases.load_case(name)
    sc = cases.build(mod, cases.resolve_params(mod, params), method)
    t = 1e300
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run(sc)
        t = min(t, time.perf_counter() - t0)
    return t, r.summary["steps"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n", type=int, default=240, help="cells per side")
    a = ap.parse_args(argv)
    print(f"{'case':16s} {'inferred s':>11s} {'forced-full s':>14s} {'ratio':>6s} {'steps':>6s}")
    res = {}
    for name, method in (("cross", "grid"), ("cross", "mpm"), ("translate", None)):
        off, steps = best(name, a.repeat, method, nx=a.n, ny=a.n)
        on, _ = best(name, a.repeat, method, nx=a.n, ny=a.n, gas_dynamics="on")
        res[(name, method)] = off
        label = f"{name} {method or ''}".strip()
        print(f"{label:16s} {off:11.3f} {on:14.3f} {on / off:6.2f} {steps:6d}")
    g, m = res[("cross", "grid")], res[("cross", "mpm")]
    print(f"cross: particles (mpm) cost {m / g:.2f}x the grid-only run")
    nx = 4 * a.n
    rem, s_rem = best("sod", a.repeat, None, nx=nx)
    lag, s_lag = best("sod", a.repeat, None, nx=nx, remap="false")
    print(f"sod {nx} cells: remap {rem:.3f} s ({s_rem} steps), Lagrangian only {lag:.3f} s "
          f"({s_lag} steps): per step {(lag / s_lag) / (rem / s_rem):.2f}x, per run "
          f"{lag / rem:.2f}x")


if __name__ == "__main__":
    main()
