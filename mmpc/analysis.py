"""What a case's analyse(state, scene) may use besides the state it is given: the exact volume
fraction of a shape in each cell, the state a scene paints at t = 0, and the cell pressure.
Case scripts import these (README, "Case scripts") rather than the modules the solver is made
of; like the scene layer, this module loads no compiled kernel."""
from __future__ import annotations

import numpy as np

from .paint import cell_fractions
from .scene import Scene
from .state import State
from .state import cell_pressure as _cell_pressure


def fractions(shape, geom, subsample: int = 1) -> np.ndarray:
    """The fraction of each interior cell (ny, nx) of the grid `geom` (state.geom) inside
    `shape`, as painting computes it: exact for a Rect (planar and r-z), else the mean over
    subsample^2 points per cell (weighted by the radius in r-z)."""
    return cell_fractions(shape, geom, subsample)


def initial_state(scene: Scene) -> State:
    """The state the scene paints at t = 0 (nothing run; its totals: mass(), internal_energy(),
    kinetic_energy())."""
    return State(scene)


def cell_pressure(state: State, scene: Scene) -> np.ndarray:
    """Each interior cell's pressure (ny, nx): the sum over the materials of vf P(rho_m, e_m),
    as the snapshots' `pressure`."""
    return _cell_pressure(state, scene)[state.geom.interior]
