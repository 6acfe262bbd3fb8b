"""The blast's peak pressure / exact p_s(r0) (median over the particles starting in 0.3-0.9 R,
3 x 3 box) at 30, 60, 120 cells: the particles' own peak, the grid's along their paths, and the
grid's at fixed cells (a grid-only run, max over time). Writes its table into
docs/verification.md ("Lagrangian history on particles").

    ./run bench peaks [--quick]
"""
from __future__ import annotations


import numpy as np

import _doc
from mmpc import cases, run
from mmpc.state import cell_pressure

HISTORY = "peak_pressure,peak_cell_pressure,origin_x,origin_y"


def fixed_cells(base, R):
    """Median over the same radii (0.3-0.9 R) of the grid-only run's peak pressure at fixed
    cells, against the exact p_s."""
    case = cases.prepare("blast", base, "grid")
    peak = {}

    def track(h):
        p = cell_pressure(h.state, h.scene)
        peak["p"] = p if "p" not in peak else np.maximum(peak["p"], p)

    r = run(case.scene, on_step=track)
    g = r.state.geom
    X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])
    rr = np.hypot(X, Y)
    sel = (rr > 0.3 * R) & (rr < 0.9 * R)
    sed = case.module.exact(case.scene)
    return np.median(peak["p"][g.interior][sel] / sed.post_shock_pressure_at(rr[sel]))


def main(argv=None):
    a = _doc.parser(__doc__, _doc.VERIFICATION).parse_args(argv)
    sizes = (15, 30) if a.quick else (30, 60, 120)
    table = _doc.Table("cells (dx)", "particles' own peak", "grid cells along the path",
                       "grid, fixed cells (Eulerian)")
    for n in sizes:
        base = {"nx": n, "ny": n, "size": 3.0, "outputs": 1}
        case = cases.prepare("blast", dict(base, history=HISTORY))
        pk = case.module.peak_pressures(run(case.scene, method=case.method))
        own = np.median(pk["peak_pressure"] / pk["p_s"])
        path = np.median(pk["peak_cell_pressure"] / pk["p_s"])
        table.row(f"{n} ({3 / n:.3g})", f"{own:.2f}", f"{path:.2f}",
                  f"{fixed_cells(base, pk['R']):.2f}")
    _doc.publish(a, "peaks", f"blast on a 3 x 3 box to t = 100, MPM (the case's own) and "
                 f"grid-only; {', '.join(map(str, sizes))} cells", table)


if __name__ == "__main__":
    main()
