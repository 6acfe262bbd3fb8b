"""The grid verification table of docs/verification.md, regenerated: each number from a run
against its exact solution (the same runs the tests bound), written as the table's block.

    ./run bench verify [--quick]
"""
from __future__ import annotations


import numpy as np

import _doc
from mmpc import run_case

FULL = {"sod": (100, 200, 400), "blast": 200}
QUICK = {"sod": (25, 50, 100), "blast": 40}


def go(name, **params):
    return run_case(name, method="grid", **params).summary


def main(argv=None):
    a = _doc.parser(__doc__, _doc.VERIFICATION).parse_args(argv)
    size = QUICK if a.quick else FULL
    ns = size["sod"]
    table = _doc.Table("quantity", "measured", "required")
    for order, label in ((1, "donor cell"), (2, "van Leer")):
        e = [go("sod", nx=n, remap_order=order)["errors"]["L1_density"] for n in ns]
        p = np.log2(e[1] / e[2])
        table.row(f"Sod L1(rho), {label}, {' / '.join(map(str, ns))} cells",
                  " / ".join(f"{v:.4f}" for v in e) + f" (order {p:.2f})",
                  "falls" + ("; <= 0.006 at 200" if order == 2 else ""))
    s = go("sod", nx=ns[1])
    drift = s["total_energy"] / s["total_energy0"] - 1
    table.row(f"Sod closed box ({ns[1]} cells): mass, total energy drift",
              f"{s['materials'][0]['mass'] / s['materials'][0]['mass0'] - 1:.1e}, {drift:.1e}",
              "<= 1e-12")
    e = go("shock1d")["errors"]
    table.row("Seed problem 2: shock position at t = 10", f"{e['shock_position']:.2f}",
              "40 +- 0.5 (one cell)")
    table.row("Seed problem 2: post-shock density", f"{e['post_shock_density_mean']:.4f}",
              "2 +- 2 %")
    e = go("noh")["errors"]
    table.row("Noh planar: post-shock density", f"{e['post_shock_density']:.4f}", "4 +- 5 %")
    nb = size["blast"]
    s = go("blast", materials=1, nx=nb, ny=nb, size=20.0 * nb / 200)
    e = s["errors"]
    table.row(f"Sedov r-z (seed 3 set-up, {nb}^2): shock radius / exact",
              f"{e['shock_radius']:.3f} / {e['shock_radius_exact']:.3f} "
              f"({100 * e['shock_radius_rel_error']:+.1f} %)", "within 3 %")
    table.row("Sedov r-z: spread of shock radius over angle (half-max / peak)",
              f"{100 * e['shock_radius_half_max_spread']:.1f} % / "
              f"{100 * e['shock_radius_spread']:.1f} %", "<= 3 % / <= 2 cells")
    drift = s["total_energy"] / s["total_energy0"] - 1
    table.row("Sedov r-z: total energy drift (area-weighted r-z)", f"{100 * drift:.1f} %",
              "reported, <= 8 %")
    _doc.publish(a, "verify", f"grid runs; Sod {', '.join(map(str, ns))} cells, seed 2 and Noh "
                 f"planar at their defaults, Sedov {nb}^2", table)


if __name__ == "__main__":
    main()
