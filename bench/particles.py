"""Particle throughput: ns per particle per step in the particle stages, and their share of the
step, at ppc = 1 and 4 (one run each, same machine state); then what MPM costs against the
grid-only run of the same case (whole runs, the two alternated, best of --repeat each).
Writes its tables into docs/performance.md.

    ./run bench particles [--n 120] [--repeat 2] [--quick]
"""
from __future__ import annotations

import time

import _doc
from mmpc import cases, run

# MPM against grid-only on the cases whose cost the particle method is judged by: pure
# advection of a body (the cross, the rotating disc) and a compressible run with particles
# in both materials (the blast at dx 0.1, 4 particles a cell)
COST = (("cross", dict(nx=480, ny=480)),
        ("vortex", dict(nx=100, ny=100, cfl=0.5)),
        ("blast", dict(nx=200, ny=200, ppc=4, size=20.0)))
QUICK_COST = (("cross", dict(nx=50, ny=50)),
              ("vortex", dict(nx=30, ny=30, cfl=0.5, t_end=0.25)),
              ("blast", dict(nx=30, ny=30, ppc=4, size=3.0, t_end=10.0)))

PARTICLE_STAGES = ("particles_move", "particles_thermo", "particle_sweep_x", "particle_sweep_y",
                   "particles_merge")


def one(name, n, ppc, **extra):
    counts = []
    r = run(cases.prepare(name, dict(nx=n, ny=n, ppc=ppc, **extra), "mpm").scene,
            on_step=lambda h: counts.append(h.part.n))
    st = {s["name"]: s["seconds"] for s in r.summary["stages"]}
    total = sum(st.values())
    part = sum(st.get(k, 0.0) for k in PARTICLE_STAGES)
    mean_n = sum(counts) / len(counts)
    return dict(steps=r.summary["steps"], particles=mean_n,
                ns_per_particle_step=part / (len(counts) * mean_n) * 1e9, share=part / total,
                sweep_ns_per_cell={k[-1]: st[k] / (len(counts) * n * n) * 1e9
                                   for k in ("particle_sweep_x", "particle_sweep_y") if k in st})


def walls(name, params, repeat):
    """Best whole-run wall time (s) of grid-only and of MPM, the two alternated run by run;
    and MPM's particle count at the end."""
    best, count = {}, 0
    for _ in range(repeat):
        for method in ("grid", "mpm"):
            case = cases.prepare(name, params, method)
            t0 = time.perf_counter()
            r = run(case.scene)
            w = time.perf_counter() - t0
            best[method] = min(best.get(method, w), w)
            if method == "mpm":
                count = r.summary["particles"]["max"]
    return best, count


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--n", type=int, default=None, help="cells per side (default 120)")
    ap.add_argument("--repeat", type=int, default=2, help="runs of each method (best taken)")
    a = ap.parse_args(argv)
    n = a.n or (30 if a.quick else 120)
    table = _doc.Table("case", "cells", "ppc", "steps", "mean particles", "ns/particle/step",
                       "share of the step", "particle sweep ns/cell (x / y)")
    for name, extra in (("cross", {}), ("blast", {"size": 20.0 * n / 200})):
        for ppc in (1, 4):
            r = one(name, n, ppc, **extra)
            sw = r["sweep_ns_per_cell"]
            table.row(name, f"{n}^2", ppc, r["steps"], f"{r['particles']:.0f}",
                      f"{r['ns_per_particle_step']:.1f}", f"{100 * r['share']:.1f} %",
                      f"{sw.get('x', 0):.0f} / {sw.get('y', 0):.0f}")
    cost = _doc.Table("case", "grid-only s", "MPM s", "MPM / grid", "max particles")
    runs = QUICK_COST if a.quick else COST
    for name, params in runs:
        w, count = walls(name, params, a.repeat)
        label = f"{name} {params['nx']}^2" + "".join(
            f", {k} {v:g}" for k, v in params.items() if k not in ("nx", "ny"))
        cost.row(label, f"{w['grid']:.2f}", f"{w['mpm']:.2f}", f"{w['mpm'] / w['grid']:.2f}",
                 count)
    # (printed as measured: into the block only)
    table.lines += ["", f"MPM against grid-only, whole runs (best of {a.repeat}, the two "
                    "alternated):", ""] + cost.lines
    _doc.publish(a, "particles", f"one thread, the particle stages' times from summary.json; "
                 f"cross and blast (dx 0.1) at {n}^2; MPM against grid-only: "
                 + ", ".join(f"{nm} {p['nx']}^2" for nm, p in runs), table)


if __name__ == "__main__":
    main()
