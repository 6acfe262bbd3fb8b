"""The particle rules' knobs against their defaults (docs/decisions.md, "Marker particles"),
in one run: the rotating disc (`vortex`, 50^2, 4 per cell, one revolution, cfl 0.5 and 0.1:
E and the centroid's lag) and the shell's MPM peak against grid-only's (110^2, cfl 0.5), at

- the defaults (min_volume 1e-6, cap 4 ppc, no momentum correction, no distance criterion);
- min_volume 0.02 (the earlier default);
- the cap doubled (max_per_cell 32);
- the paper's momentum correction on;
- merge_distance 0.1 (the paper's closeness criterion).

Writes its table into docs/verification.md.

    ./run bench merging [--shell-n 110] [--quick]     (about ten minutes at the defaults)
"""
from __future__ import annotations

import dataclasses

import _doc
from mmpc import cases, run

VARIANTS = {"defaults": {}, "min_volume 0.02": {"min_volume": 0.02},
            "max_per_cell 32": {"max_per_cell": 32},
            "momentum correction": {"momentum_correction": True},
            "merge_distance 0.1": {"merge_distance": 0.1}}


def go(name, method, params, **part):
    case = cases.prepare(name, params, method)
    sc = case.scene
    if part:
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles, **part))
    return run(sc, method=case.method, analyse=case.analyse(), monitor=case.monitor()).summary


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.VERIFICATION)
    ap.add_argument("--vortex-n", type=int, default=None, help="the disc's cells a side (50)")
    ap.add_argument("--shell-n", type=int, default=None, help="the shell's cells a side (110)")
    a = ap.parse_args(argv)
    nv = a.vortex_n or (16 if a.quick else 50)
    ns = a.shell_n or (22 if a.quick else 110)
    shell = {"nx": ns, "ny": ns}
    variants = dict(list(VARIANTS.items())[:2]) if a.quick else VARIANTS  # quick: two
    grid = go("shell", "grid", shell)["diagnostics"]["max_mean_gas_density"]
    table = _doc.Table("rules", "disc E, cfl 0.5 / 0.1", "disc centroid lag (rad), cfl 0.5 / 0.1",
                       "shell MPM peak", "/ grid-only", "shell particles max")
    for name, part in variants.items():
        e = [go("vortex", "mpm", {"nx": nv, "ny": nv, "cfl": cfl}, **part)["errors"]
             for cfl in (0.5, 0.1)]
        s = go("shell", "mpm", shell, **part)
        peak = s["diagnostics"]["max_mean_gas_density"]
        table.row(name, f"{e[0]['E_vf']:.4f} / {e[1]['E_vf']:.4f}",
                  f"{e[0]['centroid_lag']:+.5f} / {e[1]['centroid_lag']:+.5f}", f"{peak:.3f}",
                  f"{peak / grid:.3f}", s["particles"]["max"])
    table.note(f"Shell grid-only peak of the mean gas density: {grid:.3f}.")
    _doc.publish(a, "merging", f"one thread; vortex {nv}^2 (4 per cell, one revolution), "
                 f"shell {ns}^2 (cfl 0.5)", table)


if __name__ == "__main__":
    main()
