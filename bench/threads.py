"""Line-parallel sweeps: wall time of whole runs and of the sweep stages at 1 and 2 threads
(mmpc.run's threads), alternated in one process, best of --repeat each (this machine is shared).
The results are the same bit for bit at any thread count (tests/test_walk.py). Writes its table
into docs/performance.md.

    ./run bench threads [--repeat 3] [--threads 2] [--quick]
"""
from __future__ import annotations


import _doc
from mmpc import cases, run

RUNS = [("cross", "grid", {"nx": 240, "ny": 240}),
        ("cross", "mpm", {"nx": 240, "ny": 240}),
        ("blast", "mpm", {"nx": 120, "ny": 120, "size": 12.0, "ppc": 4}),
        ("shell", "mpm", {})]
QUICK = [("cross", "grid", {"nx": 40, "ny": 40}), ("cross", "mpm", {"nx": 40, "ny": 40})]
SWEEPS = ("advect_materials_x", "advect_materials_y", "particle_sweep_x", "particle_sweep_y")


def once(scene, threads):
    st = {s["name"]: s["seconds"] for s in run(scene, threads=threads).summary["stages"]}
    return sum(st.values()), st


def label(name, params):
    return f"{name} {params['nx']}^2" if "nx" in params else f"{name} (its defaults)"


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    nt = a.threads
    runs = QUICK if a.quick else RUNS
    table = _doc.Table("run", "1 thread s", f"{nt} threads s", "speed-up",
                       "sweep speed-up (x / y)")
    for name, method, params in runs:
        scene = cases.prepare(name, params, method).scene
        best = {}
        for _ in range(a.repeat):
            for t in (1, nt):
                tot, st = once(scene, t)
                b = best.setdefault(t, [tot, dict(st)])
                b[0] = min(b[0], tot)
                for k, v in st.items():
                    b[1][k] = min(b[1][k], v)
        one, many = best[1], best[nt]
        sw = [f"{k.replace('_x', ' x').replace('_y', ' y')} {one[1][k] / many[1][k]:.2f}"
              for k in SWEEPS if k in one[1]]
        table.row(f"{label(name, params)} {method}", f"{one[0]:.2f}", f"{many[0]:.2f}",
                  f"{one[0] / many[0]:.2f}", ", ".join(sw))
    _doc.publish(a, "threads", f"sum of the stage times of whole runs, best of {a.repeat}, "
                 f"1 and {nt} threads alternated; " +
                 "; ".join(f"{label(n, p)} {m}" for n, m, p in runs), table)


if __name__ == "__main__":
    main()
