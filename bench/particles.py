"""Particle throughput: ns per particle per step in the particle stages, and their share of the
step, at ppc = 1 and 4 (one run each, same machine state). Writes its table into
docs/performance.md.

    ./run bench particles [--n 120] [--quick]
"""
from __future__ import annotations


import _doc
from mmpc import cases, run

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


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--n", type=int, default=None, help="cells per side (default 120)")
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
    _doc.publish(a, "particles", f"one thread, the particle stages' times from summary.json; "
                 f"cross and blast (dx 0.1) at {n}^2", table)


if __name__ == "__main__":
    main()
