"""What the interface band saves: wall time and particle counts of grid-only, MPM everywhere and
MPM in the band, in one run (same machine state). Writes its table into docs/performance.md.

    ./run bench band [--quick]
"""
from __future__ import annotations

import time

import _doc
from mmpc import cases, run

CASES = (("cross", dict(nx=120, ny=120)),
         ("blast", dict(nx=100, ny=100, size=10.0, t_end=40.0)))
QUICK = (("cross", dict(nx=30, ny=30)),
         ("blast", dict(nx=30, ny=30, size=3.0, t_end=10.0)))


def main(argv=None):
    a = _doc.parser(__doc__, _doc.PERFORMANCE).parse_args(argv)
    runs = QUICK if a.quick else CASES
    table = _doc.Table("case", "method", "wall s", "max particles", "L1(rho)")
    ratios = []
    for name, params in runs:
        walls = {}
        for method, cov in (("grid", None), ("mpm", "all"), ("mpm", "band")):
            case = cases.prepare(name, params, method, cov)
            t0 = time.perf_counter()
            r = run(case.scene, analyse=case.analyse())
            walls[(method, cov)] = w = time.perf_counter() - t0
            e = r.summary["errors"]
            err = e.get("L1_density", e.get("L1_density_radial"))
            table.row(f"{name} {params['nx']}^2", method + (f"-{cov}" if cov else ""),
                      f"{w:.2f}", r.summary["particles"]["max"], f"{err:.4f}")
        band = walls[("mpm", "band")]
        ratios.append(f"{name}: band / all {band / walls[('mpm', 'all')]:.2f}, band / grid "
                      f"{band / walls[('grid', None)]:.2f}")
    table.note("; ".join(ratios) + ".")
    _doc.publish(a, "band", "one thread, whole runs; " + "; ".join(
        f"{n} {p['nx']}^2" + (f" box {p['size']:g} to t = {p['t_end']:g}" if "size" in p else "")
        for n, p in runs), table)


if __name__ == "__main__":
    main()
