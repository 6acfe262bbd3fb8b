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


def full_scan(h):
    """The stable dt, its kind and cell as a scan that divides every limit out finds them:
    per interior cell in row order, its x and y Courant limits and its volume-change limit
    (the kernel's formulas, in its order of operations), the first smallest strictly."""
    s, g, c = h.state, h.state.geom, h.setup
    cfl, dvmax, gam = c.dt_params["cfl"], c.dt_params["dvol_max"], 1.4
    best = (np.inf, None, -1, -1)
    ux, uy = s.ux, s.uy
    for k in range(G, G + g.ny):
        for i in range(G, G + g.nx):
            r, dx, dy = s.rho[k, i], g.dxc[i], g.dyc[k]
            c2 = max((gam - 1.0) * (s.e[k, i] + s.p[k, i] / r), 0.0)
            ceff = np.sqrt(c2 + 2.0 * s.q[k, i] / r)
            uxm = max(abs(ux[k, i]), abs(ux[k, i + 1]), abs(ux[k + 1, i]), abs(ux[k + 1, i + 1]))
            uym = max(abs(uy[k, i]), abs(uy[k, i + 1]), abs(uy[k + 1, i]), abs(uy[k + 1, i + 1]))
            vol = dx * dy * g.rc[k]
            dvt = (0.5 * dy * g.rc[k] * (ux[k, i + 1] + ux[k + 1, i + 1] - ux[k, i] - ux[k + 1, i])
                   + 0.5 * dx * (g.ry[k + 1] * (uy[k + 1, i] + uy[k + 1, i + 1])
                                 - g.ry[k] * (uy[k, i] + uy[k, i + 1]))) / vol
            for lim, kind in ((cfl * dx / (ceff + uxm), "sound" if ceff >= uxm else "velocity"),
                              (cfl * dy / (ceff + uym), "sound" if ceff >= uym else "velocity"),
                              (dvmax / abs(dvt) if dvt != 0.0 else np.inf, "divergence")):
                if lim < best[0]:
                    best = (lim, kind, k, i)
    return best


@pytest.mark.parametrize("geometry", ["planar", "axisymmetric"])
@pytest.mark.parametrize("spread", [0.5, 1e-15])
def test_the_stable_dt_is_the_full_scans(geometry, spread):
    # eos_visc_dt divides a limit out only where it may fall below the smallest so far
    # (docs/decisions.md, "Divisions only where they can change the result"): its dt, kind and
    # cell are a full scan's exactly, on random states and on states whose limits differ only
    # in their last bits (spread 1e-15: every limit is near every other, so a skip that took
    # a limit for the losing one too early would pick another cell)
    n = 24
    y0 = 0.5 if geometry == "axisymmetric" else 0.0  # (off the axis: outflow on all sides)
    sc = Scene(grid=Grid(0.0, 1.0, y0, y0 + 1.0, n, n, geometry),
               materials=[Material("gas", IdealGas(1.4))],
               regions=[Region(Everywhere(), "gas", 1.0, 1.0)], control=Control(t_end=1.0),
               boundaries=Boundaries(*["outflow"] * 4), numerics=Numerics(dvol_max=0.1),
               effects=Effects(gas_dynamics=True))
    h = Solver(sc)
    s, rng = h.state, np.random.default_rng(7)
    s.rho[...] = 1.0 + spread * rng.random(s.rho.shape)
    s.e[...] = 1.0 + spread * rng.random(s.e.shape)
    s.ux[...] = 0.3 + spread * rng.standard_normal(s.ux.shape)
    s.uy[...] = -0.2 + spread * rng.standard_normal(s.uy.shape)
    dt = h.stable_dt()
    want, kind, k, i = full_scan(h)
    assert (dt, h.dt_control) == (want, (kind, k, i))


def test_a_limit_is_left_out_only_where_its_quotient_is_not_below_dt():
    # surely_not_below, on limits within a few units in the last place of dt (where a
    # rounding decides): wherever it leaves a division out, the division rounds to >= dt;
    # and it leaves out the limits that are clearly larger (what saves the divisions)
    from mmpc._lagrange import not_below
    rng = np.random.default_rng(3)
    eps = np.finfo(float).eps
    wrong = clear = 0
    for _ in range(20000):
        b, dt = 10.0 ** rng.uniform(-3, 3), 10.0 ** rng.uniform(-6, 0)
        a = dt * b * (1.0 + eps * rng.integers(-8, 9))
        wrong += not_below(a, b, dt) and a / b < dt
        clear += not_below(2.0 * dt * b, b, dt)
    assert wrong == 0 and clear == 20000
    assert not not_below(1.0, 1.0, float("nan")) and not not_below(1.0, 1e300, 1e300)
