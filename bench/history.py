"""What history variables cost: the blast (MPM, all and band coverage) without history, with
peak_pressure, and with all six built-ins, in one run (same machine state); the
particles_history stage's time from summary.json's stage timing. A scene that declares none
runs no history stage (tests/test_history.py pins that). Writes its table into
docs/performance.md (the peak pressures against Sedov's: bench/peaks.py).

    ./run bench history [--quick]
"""
from __future__ import annotations

import time

import _doc
from mmpc import cases, run

PARAMS = dict(nx=100, ny=100, size=10.0, t_end=40.0, outputs=1)
QUICK = dict(nx=30, ny=30, size=3.0, t_end=10.0, outputs=1)
SETS = {"none": None, "1 variable": "peak_pressure",
        "6 variables": "peak_pressure,peak_density,burn_fraction,peak_cell_pressure,origin_x,"
                       "origin_y"}


def main(argv=None):
    a = _doc.parser(__doc__, _doc.PERFORMANCE).parse_args(argv)
    params = QUICK if a.quick else PARAMS
    table = _doc.Table("coverage", "history", "wall s", "/ none", "particles_history s")
    for cov in ("all", "band"):
        base = None
        for label, hist in SETS.items():
            p = dict(params, **({"history": hist} if hist else {}))
            sc = cases.prepare("blast", p, "mpm", cov).scene
            t0 = time.perf_counter()
            r = run(sc)
            w = time.perf_counter() - t0
            base = base or w
            st = {s["name"]: s["seconds"] for s in r.summary["stages"]}
            table.row(cov, label, f"{w:.2f}", f"{w / base:.2f}",
                      f"{st.get('particles_history', 0.0):.3f}")
    _doc.publish(a, "history", f"one thread, whole runs; blast MPM {params['nx']}^2, box "
                 f"{params['size']:g}, to t = {params['t_end']:g}", table)


if __name__ == "__main__":
    main()
