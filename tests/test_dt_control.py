"""Solver.dt_control: which limit set the stable time step and in which cell (as CloverLeaf
reports its dt_control), for each of the three limits where the scene makes it the smallest."""
import numpy as np
import pytest

from mmpc import (Boundaries, Control, Effects, Everywhere, Grid, IdealGas, Material, Numerics,
                  Rect, Region, Scene)
from mmpc.solver import Solver
from mmpc.state import G

N = 8  # cells per side of the unit box: cell width 1/8
CFL = 0.5


def solver(regions, sides="wall", remap=True, dvol_max=0.5):
    sc = Scene(grid=Grid(0.0, 1.0, 0.0, 1.0, N, N), materials=[Material("gas", IdealGas(1.4))],
               regions=regions, control=Control(t_end=1.0, cfl=CFL),
               boundaries=Boundaries(*[sides] * 4), numerics=Numerics(dvol_max=dvol_max),
               effects=Effects(gas_dynamics=True, remap=remap))
    return Solver(sc)


def test_sound_limits_gas_at_rest_in_its_hottest_cell():
    # at rest (no velocity, no viscosity): dt = cfl dx / c of the hot right half, c^2 = g(g-1)e
    h = solver([Region(Everywhere(), "gas", 1.0, 1.0),
               Region(Rect(0.5, 1.0, 0.0, 1.0), "gas", 1.0, 4.0)])
    dt = h.stable_dt()
    control, k, i = h.dt_control
    c_hot = np.sqrt(1.4 * 0.4 * 4.0)
    assert control == "sound"
    assert G + N // 2 <= i < G + N and G <= k < G + N  # a hot interior cell
    assert dt == pytest.approx(CFL / N / c_hot, rel=1e-14)  # the same formula: round-off


def test_flow_speed_limits_cold_gas():
    # cold (P = 0, c = 0) in uniform motion (no compression, no viscosity): dt = cfl dx / |u|
    h = solver([Region(Everywhere(), "gas", 1.0, 0.0, velocity=(2.0, 0.0))], sides="outflow")
    dt = h.stable_dt()
    assert h.dt_control[0] == "velocity"
    assert dt == pytest.approx(CFL / N / 2.0, rel=1e-14)


def test_volume_change_limits_a_fast_expansion():
    # u = x: every cell's volume grows at the rate div u = 1, so with dvol_max 0.01 the limit
    # is dt = 0.01, below the Courant limit cfl dx / (c + |u|) >= 0.5 / 8 / (0.38 + 1) = 0.045
    h = solver([Region(Everywhere(), "gas", 1.0, 0.1, velocity=lambda x, y: (x, 0.0 * x))],
              sides="outflow", dvol_max=0.01)
    dt = h.stable_dt()
    assert h.dt_control[0] == "divergence"
    assert dt == pytest.approx(0.01, rel=1e-12)  # the node velocities are exact: round-off


def test_a_lagrangian_mesh_reports_its_own_cells():
    # the pure Lagrangian mesh (no ghosts): gas at rest, hot in the top half
    h = solver([Region(Everywhere(), "gas", 1.0, 1.0),
               Region(Rect(0.0, 1.0, 0.5, 1.0), "gas", 1.0, 4.0)], remap=False)
    dt = h.moving_mesh.stable_dt()
    control, k, i = h.dt_control
    assert control == "sound" and N // 2 <= k < N and 0 <= i < N
    assert dt == pytest.approx(CFL / N / np.sqrt(1.4 * 0.4 * 4.0), rel=1e-14)
