"""What history variables cost: the blast (MPM, all and band coverage) without history, with
peak_pressure, and with all six built-ins, in one run (same machine state); the
particles_history stage's share of the step from summary.json's stage timing. A scene that
declares none runs no history stage (tests/test_history.py pins that).

    .venv/bin/python bench/history.py
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mmpc import cases, run  # noqa: E402

PARAMS = dict(nx=100, ny=100, size=10.0, t_end=40.0, outputs=1)
SETS = {"none": None, "1 var": "peak_pressure",
        "6 vars": "peak_pressure,peak_density,burn_fraction,peak_cell_pressure,origin_x,origin_y"}


def main():
    mod = cases.load_case("blast")
    print(f"{'coverage':8s} {'history':7s} {'wall s':>7s} {'/ none':>7s} {'stage s':>8s}")
    for cov in ("all", "band"):
        base = None
        for label, hist in SETS.items():
            p = dict(PARAMS, **({"history": hist} if hist else {}))
            sc = cases.build(mod, cases.resolve_params(mod, p), "mpm", cov)
            t0 = time.perf_counter()
            r = run(sc)
            w = time.perf_counter() - t0
            base = base or w
            st = {s["name"]: s["seconds"] for s in r.summary["stages"]}
            print(f"{cov:8s} {label:7s} {w:7.2f} {w / base:7.2f} "
                  f"{st.get('particles_history', 0.0):8.3f}", flush=True)


if __name__ == "__main__":
    main()
