"""The README's merging-threshold measurements (Decisions, "Merging thresholds"), in one run:

- the square in pure advection at cfl 0.5 / 0.25 / 0.1: grid-only against MPM (1 per cell)
  with the default small-volume merge (min_volume 0.02) and without it;
- the square (gas dynamics) and the cross with 4 per cell at the defaults and at (0.05, 0.005);
- Particles.front_far (the far-side fraction below which a particle material in the acceptor
  goes before the grid materials the acceptor lacks) at 0 (the paper's order and the priority
  rule alone, as before the rule) / 0.25 / 0.5 / 0.75 / 1: the square in
  pure advection at cfl 0.5 and 0.1, the cross (L1 of density);
- the shell's MPM peak (median over cfl 0.45 / 0.5 / 0.55) at min_volume 0.005 / 0.01 / 0.02,
  and grid-only's beside it (min_volume 0 is left out: the shell's particle count then
  explodes and one run took 20 minutes, peak 7.2).

    .venv/bin/python bench/merging.py     (a few minutes)
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mmpc import cases, run  # noqa: E402
from mmpc.scene import Effects  # noqa: E402


def l1vf(case, method, params, gas=None, key="L1_vf", **part):
    mod = cases.load_case(case)
    sc = cases.build(mod, cases.resolve_params(mod, params), method)
    if gas is not None:
        sc = dataclasses.replace(sc, effects=Effects(gas_dynamics=gas))
    if part:
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles, **part))
    return run(sc, analyse=mod.analyse).summary["errors"][key]


def main():
    print("square, pure advection, L1(vf): grid / MPM min_volume 0.02 / MPM min_volume 0")
    for cfl in (0.5, 0.25, 0.1):
        p = {"cfl": cfl}
        print(f"  cfl {cfl:4}: {l1vf('square', 'grid', p, False):.4f} / "
              f"{l1vf('square', 'mpm', p, False):.4f} / "
              f"{l1vf('square', 'mpm', p, False, min_volume=0.0):.4f}", flush=True)
    print("4 per cell, L1(vf): defaults (0.1, 0.02) / (0.05, 0.005); 1 per cell at defaults")
    for case in ("square", "cross"):
        print(f"  {case}: {l1vf(case, 'mpm', {'ppc': 4}):.4f} / "
              f"{l1vf(case, 'mpm', {'ppc': 4}, merge_distance=0.05, min_volume=0.005):.4f}; "
              f"{l1vf(case, 'mpm', {}):.4f}", flush=True)
    print("front_far: square cfl 0.5 / cfl 0.1 L1(vf), cross L1(rho)")
    for ff in (0.0, 0.25, 0.5, 0.75, 1.0):
        cross = l1vf("cross", "mpm", {}, key="L1_density", front_far=ff)
        print(f"  {ff:4}: {l1vf('square', 'mpm', {'cfl': 0.5}, False, front_far=ff):.4f} / "
              f"{l1vf('square', 'mpm', {'cfl': 0.1}, False, front_far=ff):.4f}, {cross:.4f}",
              flush=True)
    mod = cases.load_case("shell")
    peaks = [run(cases.build(mod, cases.resolve_params(mod, {"cfl": cfl}), "grid"),
                 monitor=mod.monitor()).summary["diagnostics"]["max_mean_gas_density"]
             for cfl in (0.45, 0.5, 0.55)]
    print("shell grid-only peak: " + " / ".join(f"{p:.2f}" for p in peaks)
          + f" (median {np.median(peaks):.2f})", flush=True)
    for mv in (0.005, 0.01, 0.02):
        peaks = []
        for cfl in (0.45, 0.5, 0.55):
            sc = cases.build(mod, cases.resolve_params(mod, {"cfl": cfl}), "mpm")
            sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles,
                                                                       min_volume=mv))
            d = run(sc, monitor=mod.monitor()).summary["diagnostics"]
            peaks.append(d["max_mean_gas_density"])
        print(f"shell MPM peak, min_volume {mv}: " + " / ".join(f"{p:.2f}" for p in peaks)
              + f" (median {np.median(peaks):.2f})", flush=True)


if __name__ == "__main__":
    main()
