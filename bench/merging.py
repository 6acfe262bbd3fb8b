"""The particle rules' knobs against their defaults (docs/decisions.md, "Marker particles"),
in one run: the rotating disc (`vortex`, 50^2, 4 per cell, one revolution, cfl 0.5 and 0.1:
E and the centroid's lag) and the shell's MPM peak against grid-only's (110^2, cfl 0.5), at

- the defaults (min_volume 1e-6, cap 4 ppc, no momentum correction, no distance criterion);
- min_volume 0.02 (the earlier default);
- the cap doubled (max_per_cell 32);
- the paper's momentum correction on;
- merge_distance 0.1 (the paper's closeness criterion).

    .venv/bin/python bench/merging.py     (about ten minutes)
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mmpc import cases, run  # noqa: E402

VARIANTS = {"defaults": {}, "min_volume 0.02": {"min_volume": 0.02},
            "max_per_cell 32": {"max_per_cell": 32},
            "momentum correction": {"momentum_correction": True},
            "merge_distance 0.1": {"merge_distance": 0.1}}


def go(case, method, params, **part):
    mod = cases.load_case(case)
    sc = cases.build(mod, cases.resolve_params(mod, params), method)
    if part:
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles, **part))
    r = run(sc, analyse=getattr(mod, "analyse", None),
            monitor=mod.monitor() if hasattr(mod, "monitor") else None)
    return r.summary


def main():
    grid = go("shell", "grid", {})["diagnostics"]["max_mean_gas_density"]
    print(f"shell grid-only peak {grid:.3f}")
    for name, part in VARIANTS.items():
        row = []
        for cfl in (0.5, 0.1):
            e = go("vortex", "mpm", {"nx": 50, "ny": 50, "cfl": cfl}, **part)["errors"]
            row.append(f"cfl {cfl}: E {e['E_vf']:.4f} lag {e['centroid_lag']:+.5f}")
        s = go("shell", "mpm", {}, **part)
        peak = s["diagnostics"]["max_mean_gas_density"]
        print(f"{name:20s} vortex {'; '.join(row)}; shell {peak:.3f} ({peak / grid:.3f} of "
              f"grid), particles max {s['particles']['max']}", flush=True)


if __name__ == "__main__":
    main()
