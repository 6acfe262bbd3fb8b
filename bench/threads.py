"""Threads: wall time of whole runs and of their sweep stages at 1 and 2 threads (mmpc.run's
threads), alternated in one process, best of --repeat each (this machine is shared); for the
single-material run that moves every cell (Noh cylindrical, 40 steps) every stage's time per
cell and step at both counts. The results are the same bit for bit at any thread count
(tests/test_walk.py). Writes its tables into docs/performance.md.

    ./run bench threads [--repeat 3] [--threads 2] [--quick]
"""
from __future__ import annotations

import subprocess
import sys

import _doc
from mmpc import cases, run

NOH = ("noh", "grid", {"nx": 960, "ny": 960, "geometry": "cylindrical", "steps": 40})
RUNS = [NOH,
        ("cross", "grid", {"nx": 240, "ny": 240}),
        ("cross", "mpm", {"nx": 240, "ny": 240}),
        ("blast", "mpm", {"nx": 120, "ny": 120, "size": 12.0, "ppc": 4}),
        ("shell", "mpm", {})]
QUICK = [("noh", "grid", {"nx": 80, "ny": 80, "geometry": "cylindrical", "steps": 40}),
         ("cross", "grid", {"nx": 40, "ny": 40}), ("cross", "mpm", {"nx": 40, "ny": 40})]
SWEEPS = ("advect_cells_x", "advect_cells_y", "advect_mom_x", "advect_mom_y",
          "advect_materials_x", "advect_materials_y", "particle_sweep_x", "particle_sweep_y")


def once(scene, threads, steps=None):
    res = run(scene, threads=threads, max_steps=steps)
    st = {s["name"]: s["seconds"] for s in res.summary["stages"]}
    return sum(st.values()), st, res.summary["steps"]


def label(name, params):
    if "nx" not in params:
        return f"{name} (its defaults)"
    geometry = f" {params['geometry']}" if "geometry" in params else ""
    steps = f", {params['steps']} steps" if "steps" in params else ""
    return f"{name}{geometry} {params['nx']}^2{steps}"


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    nt = a.threads
    runs = QUICK if a.quick else RUNS
    table = _doc.Table("run", "1 thread s", f"{nt} threads s", "speed-up",
                       "sweep speed-up (x / y)")
    stages = None
    for name, method, given in runs:
        params = dict(given)
        steps = params.pop("steps", None)
        scene = cases.prepare(name, params, method).scene
        best = {}
        for _ in range(a.repeat):
            for t in (1, nt):
                tot, st, done = once(scene, t, steps)
                b = best.setdefault(t, [tot, dict(st)])
                b[0] = min(b[0], tot)
                for k, v in st.items():
                    b[1][k] = min(b[1][k], v)
        one, many = best[1], best[nt]
        if name == "noh":
            stages = stage_table(one[1], many[1], nt, done * params["nx"] * params["ny"])
        sw = [f"{k.replace('_x', ' x').replace('_y', ' y')} {one[1][k] / many[1][k]:.2f}"
              for k in SWEEPS if k in one[1]]
        table.row(f"{label(name, given)} {method}", f"{one[0]:.2f}", f"{many[0]:.2f}",
                  f"{one[0] / many[0]:.2f}", ", ".join(sw))
    if stages is not None:
        table.lines += [""] + stages.lines
    table.note(f"This machine's ceiling for {nt} threads in the same sitting: {nt} one-thread "
               f"processes at once (Noh 480^2) do {ceiling(nt, 1 if a.quick else a.repeat):.2f}x "
               f"the work of one alone.")
    _doc.publish(a, "threads", f"sum of the stage times of whole runs, best of {a.repeat}, "
                 f"1 and {nt} threads alternated; " +
                 "; ".join(f"{label(n, p)} {m}" for n, m, p in runs), table)


# one process's step loop (Noh cylindrical 480^2, 20 steps), started when its parent says go
ALONE = """
import sys, time
from mmpc import cases
from mmpc.solver import Solver
h = Solver(cases.prepare("noh", {"nx": 480, "ny": 480, "geometry": "cylindrical"}, "grid").scene)
h.step(h.choose_dt(1e9))
print("ready", flush=True)
sys.stdin.readline()
t0 = time.perf_counter()
for _ in range(20):
    h.step(h.choose_dt(1e9))
print(time.perf_counter() - t0, flush=True)
"""


def timed_loops(count):
    """The step loop's seconds in `count` processes whose loops start together."""
    procs = [subprocess.Popen([sys.executable, "-c", ALONE], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(count)]
    for p in procs:
        assert p.stdout.readline().strip() == "ready"
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    return [float(p.communicate()[0]) for p in procs]


def ceiling(nt, repeat):
    """What nt cores give here: nt one-thread processes whose step loops run at the same time
    do nt times the work of one; the ratio of that throughput to one process alone, the median
    of `repeat`. The cores share the memory bandwidth and the last-level cache, and a virtual
    machine's cores may share more, so this bounds what an nt-thread run can gain in the same
    sitting."""
    got = sorted(nt * timed_loops(1)[0] / max(timed_loops(nt)) for _ in range(repeat))
    return got[len(got) // 2]


def stage_table(one, many, nt, cell_steps):
    """Noh's stages, ns per cell per step at 1 and nt threads, largest first."""
    t = _doc.Table("Noh stage", "1 thread ns/cell/step", f"{nt} threads ns/cell/step",
                   "speed-up")
    for k in sorted(one, key=lambda k: -one[k]):
        if one[k] * 1e9 / cell_steps >= 0.5:
            t.row(k, f"{one[k] * 1e9 / cell_steps:.1f}", f"{many[k] * 1e9 / cell_steps:.1f}",
                  f"{one[k] / many[k]:.2f}")
    rest = [k for k in one if one[k] * 1e9 / cell_steps < 0.5]
    if rest:
        t.row(f"the other {len(rest)} (halos, books)",
              f"{sum(one[k] for k in rest) * 1e9 / cell_steps:.1f}",
              f"{sum(many[k] for k in rest) * 1e9 / cell_steps:.1f}", "")
    return t


if __name__ == "__main__":
    main()
