"""Hard cases stay numerically stable: checked after every step, not from files.

Each case runs with the methods that make sense for it. After every step: finite fields,
density > 0 where a non-void material is, specific internal energy >= -EPS_E, volume fractions
in [0, 1] summing to 1, each material's mass conserved to MASS_TOL (counting what left through
open sides), and with particles: V_xi = sum V_p, positive volumes, the cap per cell, the band.
Fast versions here; `-m slow` runs the long ones.
"""
import numpy as np
import pytest

from hardcase import LONG, LONG_IDS, MASS_TOL, PIC_NOISE, Watch, hard
from helpers import run_case, shared_run
from mmpc.checks import InvariantError, particle_invariants


@pytest.mark.parametrize("geometry", [
    "planar", "cylindrical", "axisymmetric"])
def test_noh(geometry):
    r, w = hard("noh", None, geometry=geometry, nx=40, ny=2 if geometry == "planar" else 40)
    assert r.summary["complete"] and w.rho_min > 0 and w.mass_err <= MASS_TOL


@pytest.mark.parametrize("method,coverage", [("grid", None), ("mpm", "all"), ("mpm", "band")])
def test_sedov_near_zero_ambient(method, coverage):
    # (not PIC: with both materials on particles, cells the expanding gas leaves without a
    # particle become empty -- PIC's own failure, there is no material left to fill them)
    # ambient energy 1e-12 of the blast's: near-zero pressure ahead of the shock
    r, w = hard("blast", method, coverage, nx=40, ny=40, size=4.0, t_end=20.0, ppc=1,
                ambient_energy=1e-12)
    assert abs(r.summary["errors"]["shock_radius_rel_error"]) < 0.1


def test_toro_123_near_vacuum():
    r, w = hard("sod", None, problem="toro123", t_end=0.15, nx=200)
    assert w.rho_min > 0  # two strong rarefactions leave rho ~ 0.02 in the middle


@pytest.mark.parametrize("method,coverage", [("grid", None), ("mpm", "all"), ("mpm", "band")])
def test_shell_past_peak_compression(method, coverage):
    # the shell with void outside, to t = 0.55: past the peak (~0.37) into the rebound
    r, w = hard("shell", method, coverage, nx=44, ny=44, t_end=0.55)
    d = r.summary["diagnostics"]
    assert d["t_max_mean_gas_density"] < 0.55  # the peak is passed: the gas rebounds


def test_shell_grid_full_resolution_small_step():
    # seed resolution (110^2) at cfl 0.45 through the rebound: a shell remnant of 4e-18 of a
    # cell, between cells without shell material in the other sweep, once took the raw quotient
    # of two cancelled energy sums (e = 6e12) and the run was NaN two steps later (t = 0.228)
    r, w = hard("shell", "grid", None, cfl=0.45)
    ref = shared_run("shell", method="grid").summary["diagnostics"]["max_mean_gas_density"]
    # the peak as at cfl 0.5: the step size moves it by < 0.1 % when nothing breaks (measured
    # 20.188 against 20.191)
    assert abs(r.summary["diagnostics"]["max_mean_gas_density"] / ref - 1) < 0.01


def test_shell_grid_220_near_massless_node():
    # 220^2 past t = 0.043, where a shell remnant of 2e-34 of a cell beside void once took a
    # kinetic-energy defect of 1e15 per unit mass from a near-massless node with |u| < 1 around:
    # velocities of 1e14 the next step and dt = 1e-17 for ever after (the run stalled). The
    # guard: _remap.defect_bounded holds a defect within 2 max |u|^2 of the velocities mixed. Snapshots every 0.05 as in
    # the default run: the step sequence that met it. The shell moves at ~1 and its sound speed
    # is ~4: a healthy step at this cell size is ~4e-4 (about 230 steps to t = 0.1)
    steps, w = [], Watch()

    def each(h):
        w(h)  # the suite's invariants, every step
        steps.append(h.state.dt_prev)
        assert len(steps) < 2000, f"stalled at t = {h.state.t} with dt = {h.state.dt_prev:.1e}"
    r = run_case("shell", method="grid", nx=220, ny=220, t_end=0.1, outputs=2, on_step=each)
    assert min(steps[5:]) > 1e-4  # (after the start-up ramp; measured 4.1e-4 at the least)
    assert max(np.abs(r.state.ux).max(), np.abs(r.state.uy).max()) < 10.0


@pytest.mark.parametrize("method,coverage", [
    ("grid", None), ("mpm", "all"), ("mpm", "band"),
    pytest.param("pic", "all", marks=pytest.mark.xfail(strict=True, reason=PIC_NOISE))])
def test_density_ratio_1e4_contact(method, coverage):
    r, w = hard("square", method, coverage, ratio=1e4, nx=40, ny=40, t_end=3.0)
    e = r.summary["errors"]
    assert e["velocity_deviation"] < 1e-9 and e["pressure_deviation"] < 1e-9




@pytest.mark.slow
@pytest.mark.parametrize("case,method,coverage,params", LONG, ids=LONG_IDS)
def test_long(case, method, coverage, params):
    # the grid shell at 110^2 to t = 0.6 guards the remnant bounds of the multi-material sweep
    # (_inline.grid_material): a round-off remnant of shell material leaving a cell at the
    # symmetry plane once took e = 1.7e12 from the quotient of two cancelled sums, NaN past
    # t = 0.25
    r, w = hard(case, method, coverage, **params)
    assert r.summary["complete"] and w.rho_min > 0 and w.mass_err <= MASS_TOL


@pytest.mark.parametrize("coverage", ["all", "band"])
def test_particle_storm(coverage):
    # a frozen rotation splits the dye's particles at every face: counts stay bounded, merging
    # keeps up, and no particle gets vanishingly small
    seen = {"vmin": np.inf}

    def also(h):
        P = h.part
        n = P.n
        if n:
            cv = h.state.geom.vol[P.pk[:n], P.pi[:n]]
            seen["vmin"] = min(seen["vmin"], float((P.vol[:n] / cv).min()))

    w = Watch()

    def hook(h):
        w(h)
        also(h)

    r = run_case("vortex", method="mpm", coverage=coverage, on_step=hook, t_end=0.5)
    cells = 40 * 40
    print(f"vortex {coverage}: steps {r.summary['steps']}, max particles {w.pmax}, "
          f"min V_p / V_cell {seen['vmin']:.2e}")
    assert w.pmax <= 4 * 4 * cells  # the cap: 4 ppc x 4 per cell at most, everywhere
    assert seen["vmin"] > 1e-14


@pytest.mark.slow
def test_particle_storm_long():
    # 10^4 steps guard the remnant rule of _inline.settle below 1e-12 of the cell: a water
    # remnant of 1e-321 of a cell once reached a density of 1e308 here
    w = Watch()
    r = run_case("vortex", method="mpm", on_step=w, t_end=40.0, outputs=1)
    assert r.summary["steps"] >= 10_000 and w.pmax <= 4 * 4 * 1600


@pytest.mark.parametrize("remap_order", [2, 3])
def test_momentum_guard_opposed_corners(remap_order):
    # a cell whose corner velocities cancel at its particles: particle momentum ~ 0, lambda
    # undefined -> no correction, no NaN (with van Leer and with PPM)
    from mmpc import (Boundaries, Control, Everywhere, Grid, IdealGas, Material, Numerics,
                      Particles, Rect, Region, Scene)
    from mmpc.solver import Solver

    def shear(x, y):
        return np.where((np.round(x * 4) + np.round(y * 4)) % 2 == 0, 1.0, -1.0) * 0.01, 0 * x

    sc = Scene(grid=Grid(0, 1, 0, 1, 4, 4),
               materials=[Material("a", IdealGas(1.4)), Material("b", IdealGas(1.4))],
               regions=[Region(Everywhere(), "a", 1.0, 1.0, velocity=shear),
                        Region(Rect(0.25, 0.75, 0.25, 0.75), "b", 2.0, 1.0, velocity=shear)],
               control=Control(t_end=1.0), boundaries=Boundaries(),
               numerics=Numerics(remap_order=remap_order),
               particles=Particles(method="mpm", materials=("b",), ppc=1))
    h = Solver(sc)
    for _ in range(5):
        h.step(h.choose_dt(1.0))
        particle_invariants(h)
    assert np.all(np.isfinite(h.part.x[:h.part.n]))
