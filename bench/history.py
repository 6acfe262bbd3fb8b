"""What history variables cost: the blast (MPM, all and band coverage) without history, with
peak_pressure, and with all six built-ins, in one run (same machine state); the
particles_history stage's share of the step from summary.json's stage timing. A scene that
declares none runs no history stage (tests/test_history.py pins that).
With --peaks: the README's table of the blast's peak pressure / exact p_s(r0) (median over the
particles starting in 0.3-0.9 R, 3 x 3 box) at 30, 60, 120 cells: the particles' own peak, the
grid's along their paths, and the grid's at fixed cells (a grid-only run, max over time).

    .venv/bin/python bench/history.py [--peaks]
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


def peaks():
    import numpy as np
    from mmpc.state import cell_pressure
    mod = cases.load_case("blast")
    print(f"{'cells':>5s} {'own':>6s} {'path':>6s} {'fixed':>6s}")
    for n in (30, 60, 120):
        base = {"nx": n, "ny": n, "size": 3.0, "outputs": 1}
        sc = cases.build(mod, cases.resolve_params(mod, dict(
            base, history="peak_pressure,peak_cell_pressure,origin_x,origin_y")))
        pk = mod.peak_pressures(run(sc))
        own = np.median(pk["peak_pressure"] / pk["p_s"])
        path = np.median(pk["peak_cell_pressure"] / pk["p_s"])
        grid = cases.build(mod, cases.resolve_params(mod, base), "grid")
        peak = {}

        def track(h):
            p = cell_pressure(h.state, h.scene)
            peak["p"] = p if "p" not in peak else np.maximum(peak["p"], p)

        r = run(grid, on_step=track)
        g = r.state.geom
        X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])
        rr = np.hypot(X, Y)
        sel = (rr > 0.3 * pk["R"]) & (rr < 0.9 * pk["R"])
        sed = mod.exact(grid)
        fixed = np.median(peak["p"][g.interior][sel] / sed.post_shock_pressure_at(rr[sel]))
        print(f"{n:5d} {own:6.2f} {path:6.2f} {fixed:6.2f}", flush=True)


def main():
    if "--peaks" in sys.argv:
        return peaks()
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
