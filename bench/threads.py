"""Line-parallel sweeps: wall time of whole runs and of the sweep stages at 1 and 2 threads
(mmpc.run's threads), alternated in one process, best of --repeat each (this machine is shared).
The results are the same bit for bit at any thread count (tests/test_walk.py).

    .venv/bin/python bench/threads.py [--repeat 3] [--threads 2]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mmpc import cases, run  # noqa: E402

RUNS = [("cross", "grid", {"nx": 240, "ny": 240}),
        ("cross", "mpm", {"nx": 240, "ny": 240}),
        ("blast", "mpm", {"nx": 120, "ny": 120, "size": 12.0, "ppc": 4}),
        ("shell", "mpm", {})]
SWEEPS = ("advect_materials_x", "advect_materials_y", "particle_sweep_x", "particle_sweep_y")


def once(name, method, params, threads):
    mod = cases.load_case(name)
    r = run(cases.build(mod, cases.resolve_params(mod, params), method), threads=threads)
    st = {s["name"]: s["seconds"] for s in r.summary["stages"]}
    return sum(st.values()), st


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    nt = a.threads
    print(f"{'run':12s} {'1 thread s':>11s} {f'{nt} threads s':>12s} {'speed-up':>9s}   sweeps "
          f"(x / y speed-up)")
    for name, method, params in RUNS:
        best = {}
        for _ in range(a.repeat):
            for t in (1, nt):
                tot, st = once(name, method, params, t)
                b = best.setdefault(t, [tot, dict(st)])
                b[0] = min(b[0], tot)
                for k, v in st.items():
                    b[1][k] = min(b[1][k], v)
        one, many = best[1], best[nt]
        sw = [f"{k.rsplit('_', 1)[1]} {one[1][k] / many[1][k]:.2f}" for k in SWEEPS
              if k in one[1]]
        print(f"{name + ' ' + method:12s} {one[0]:11.2f} {many[0]:12.2f} {one[0] / many[0]:9.2f}"
              f"   {' / '.join(sw)}", flush=True)


if __name__ == "__main__":
    main()
