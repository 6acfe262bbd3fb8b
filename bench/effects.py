"""What skipping stages saves: the same case with gas dynamics inferred off and forced on,
timed in one run (best of `--repeat`), and the ratio; and Sod with the remap against a pure
Lagrangian run (no remap stage), per step and per run. Writes its table into
docs/performance.md.

    ./run bench effects [--repeat 3] [--n 240] [--quick]
"""
from __future__ import annotations

import time

import _doc
from mmpc import cases, run


def best(name, repeat, method=None, **params):
    sc = cases.prepare(name, params, method).scene
    t = 1e300
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run(sc)
        t = min(t, time.perf_counter() - t0)
    return t, r.summary["steps"]


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n", type=int, default=None, help="cells per side (default 240)")
    a = ap.parse_args(argv)
    n = a.n or (30 if a.quick else 240)
    table = _doc.Table("run", "inferred s", "forced full s", "forced / inferred", "steps")
    res = {}
    for name, method in (("cross", "grid"), ("cross", "mpm"), ("translate", None)):
        off, steps = best(name, a.repeat, method, nx=n, ny=n)
        on, _ = best(name, a.repeat, method, nx=n, ny=n, gas_dynamics="on")
        res[(name, method)] = off
        table.row(f"{name} {method or ''}".strip(), f"{off:.3f}", f"{on:.3f}",
                  f"{on / off:.2f}", steps)
    g, m = res[("cross", "grid")], res[("cross", "mpm")]
    nx = 4 * n
    rem, s_rem = best("sod", a.repeat, None, nx=nx)
    lag, s_lag = best("sod", a.repeat, None, nx=nx, remap="false")
    table.note(f"`cross`: the particles (MPM) cost {m / g:.2f}x the grid-only run (inferred).",
               f"Sod {nx} cells: remap {rem:.3f} s ({s_rem} steps), pure Lagrangian "
               f"(`remap=false`) {lag:.3f} s ({s_lag} steps): "
               f"{(lag / s_lag) / (rem / s_rem):.2f}x the remap run per step, {lag / rem:.2f}x "
               f"per run.")
    _doc.publish(a, "effects", f"whole runs, best of {a.repeat}, one thread; cross and "
                 f"translate {n}^2, Sod {nx} cells", table)


if __name__ == "__main__":
    main()
