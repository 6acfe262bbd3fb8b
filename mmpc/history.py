"""Lagrangian history variables on particles (docs/method.md, "History variables in the band";
docs/verification.md): the built-in update rules.

A scene declares them by name (`Particles(history=("peak_pressure",))`, or
`mmpc run CASE --set history=peak_pressure,burn_fraction`). Each has
- an update applied in the Lagrangian stage from the particle's own state (`_plagrange.history`),
- a combine rule for merging and for the grid copy: "mass" (mass-weighted mean, so the mass
  integral of the variable is conserved; the default of every built-in) or "max" (the largest
  of the parts), chosen per variable as `name:max` / `name:mass`,
- an initial value at seeding.

Why peaks merge mass-weighted by default: a merge joins parcels of different Lagrangian points,
and "max" hands the largest peak of any fragment to the whole parcel. On the blast (seed problem
3, 30 x 30 cells on a 3 x 3 box) max-merging spread one early value, 14 x the exact p_s, to
every shocked particle (median peak / p_s = 31); mass-weighted merging gives 0.41 there and
converges (0.56 at 60, 0.70 at 120 cells).

Splitting copies a particle's values to both parts. Each particle material also keeps a grid
copy of every variable (per cell), used where the material is in grid form (outside the band):
it is advected with the material's mass fluxes by the same combine rule, updated from the
material's cell state, fed by particles that are deleted into the grid form and read by the
particles created from it, so a history survives leaving the band.
"""
from __future__ import annotations

from typing import Dict, NamedTuple

from .validate import SceneError


class Rule(NamedTuple):
    combine: str     # "max" or "mass"
    help: str


# The kernel's switch of each is _plagrange.History.NAME (upper case; stages/history.py).
RULES: Dict[str, Rule] = {
    "peak_pressure": Rule("mass", "the largest pressure of the particle's own state so far"),
    "peak_density": Rule("mass", "the largest density of the particle so far"),
    "burn_fraction": Rule("mass", "lambda with d lambda/dt = k (1 - lambda) (P / P_ref)^m "
                                  "(Particles.burn = (k, P_ref, m)), from 0"),
    "peak_cell_pressure": Rule("mass", "the largest pressure of the cell the particle is in "
                                       "(the grid's value along the particle's path)"),
    "origin_x": Rule("mass", "the x where the particle's material started (a label)"),
    "origin_y": Rule("mass", "the y (or r) where the particle's material started"),
}


COMBINES = ("mass", "max")


def parse(entry: str):
    """'name' or 'name:combine' -> (name, combine); raises SceneError in one line."""
    name, _, comb = entry.strip().partition(":")
    if name not in RULES:
        raise SceneError(f"history: got {name!r}, allowed one of {', '.join(RULES)}")
    comb = comb or RULES[name].combine
    if comb not in COMBINES:
        raise SceneError(f"history {name}: combine rule {comb!r}, allowed one of "
                         f"{', '.join(COMBINES)}")
    return name, comb


def names(entries):
    return tuple(parse(e)[0] for e in entries)

