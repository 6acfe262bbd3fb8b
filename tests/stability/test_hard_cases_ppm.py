"""The hard cases of test_hard_cases.py with the PPM remap (remap_order = 3; docs/method.md,
"PPM remap"): the same cases, methods, invariants after every step (Watch) and assertions as
there, the long versions from the same list (hardcase.LONG; the momentum guard runs with PPM in
test_hard_cases.py). With particles,
PPM is the momentum remap's and the grid materials' of the grid sweeps; a particle sweep's grid
materials take the limited (order 2) correction (docs/decisions.md, "PPM remap")."""
import numpy as np
import pytest

from helpers import run_case
from hardcase import LONG, LONG_IDS, MASS_TOL, PIC_NOISE, Watch, hard

PPM = 3
# with particles the particle sweeps advect the cells (PPM reaches the momentum remap only):
# those versions run with -m slow; the default suite has the grid-only ones (a few seconds)
SLOW = pytest.mark.slow


@pytest.mark.parametrize("geometry", ["planar", "cylindrical", "axisymmetric"])
def test_noh_ppm(geometry):
    hard("noh", None, geometry=geometry, nx=40, ny=2 if geometry == "planar" else 40,
         remap_order=PPM)


@pytest.mark.parametrize("method,coverage", [
    ("grid", None), pytest.param("mpm", "all", marks=SLOW),
    pytest.param("mpm", "band", marks=SLOW)])
def test_sedov_near_zero_ambient_ppm(method, coverage):
    r, w = hard("blast", method, coverage, nx=40, ny=40, size=4.0, t_end=20.0, ppc=1,
                ambient_energy=1e-12, remap_order=PPM)
    assert abs(r.summary["errors"]["shock_radius_rel_error"]) < 0.1


def test_toro_123_near_vacuum_ppm():
    r, w = hard("sod", None, problem="toro123", t_end=0.15, nx=200, remap_order=PPM)
    assert w.rho_min > 0


@pytest.mark.parametrize("method,coverage", [
    ("grid", None), pytest.param("mpm", "all", marks=SLOW),
    pytest.param("mpm", "band", marks=SLOW)])
def test_shell_past_peak_compression_ppm(method, coverage):
    r, w = hard("shell", method, coverage, nx=44, ny=44, t_end=0.55, remap_order=PPM)
    assert r.summary["diagnostics"]["t_max_mean_gas_density"] < 0.55


@pytest.mark.slow
def test_shell_grid_full_resolution_small_step_ppm():
    r, w = hard("shell", "grid", None, cfl=0.45, remap_order=PPM)
    ref = run_case("shell", method="grid", remap_order=PPM)
    ref = ref.summary["diagnostics"]["max_mean_gas_density"]
    # the peak as at cfl 0.5 within 1 % (test_hard_cases.py: the step size moves it by < 0.1 %)
    assert abs(r.summary["diagnostics"]["max_mean_gas_density"] / ref - 1) < 0.01


@pytest.mark.slow
def test_shell_grid_220_near_massless_node_ppm():
    # as test_hard_cases.py: a healthy step at this cell size is ~4e-4, velocities stay ~1
    steps, w = [], Watch()

    def each(h):
        w(h)
        steps.append(h.state.dt_prev)
        assert len(steps) < 2000, f"stalled at t = {h.state.t} with dt = {h.state.dt_prev:.1e}"
    r = run_case("shell", method="grid", nx=220, ny=220, t_end=0.1, outputs=2, on_step=each,
                 remap_order=PPM)
    assert min(steps[5:]) > 1e-4
    assert max(np.abs(r.state.ux).max(), np.abs(r.state.uy).max()) < 10.0


@pytest.mark.parametrize("method,coverage", [
    ("grid", None), ("mpm", "all"), ("mpm", "band"),
    pytest.param("pic", "all", marks=pytest.mark.xfail(strict=True, reason=PIC_NOISE))])
def test_density_ratio_1e4_contact_ppm(method, coverage):
    r, w = hard("square", method, coverage, ratio=1e4, nx=40, ny=40, t_end=3.0,
                remap_order=PPM)
    e = r.summary["errors"]
    assert e["velocity_deviation"] < 1e-9 and e["pressure_deviation"] < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("case,method,coverage,params", LONG, ids=LONG_IDS)
def test_long_ppm(case, method, coverage, params):
    r, w = hard(case, method, coverage, remap_order=PPM, **params)
    assert r.summary["complete"] and w.rho_min > 0 and w.mass_err <= MASS_TOL


def _ppm_scene(name, method, coverage=None, **params):
    """A case's scene with remap_order 3 set on its Numerics (for cases that do not declare
    remap_order themselves)."""
    import dataclasses
    from mmpc import cases
    sc = cases.prepare(name, params, method, coverage).scene
    return dataclasses.replace(sc, numerics=dataclasses.replace(sc.numerics, remap_order=PPM))


@SLOW
@pytest.mark.parametrize("coverage", ["all", "band"])
def test_particle_storm_ppm(coverage):
    # the frozen rotation of test_hard_cases.py: counts bounded by the cap, no vanishing
    # particle, the suite's invariants every step (pure advection on particles: the particle
    # sweeps advect the cells and there is no momentum remap, so order 3 runs the order-2
    # arithmetic; -m slow)
    from mmpc import run
    sc = _ppm_scene("vortex", "mpm", coverage, t_end=0.5)
    w = Watch()
    vmin = [np.inf]

    def hook(h):
        w(h)
        P = h.part
        if P.n:
            cv = h.state.geom.vol[P.pk[:P.n], P.pi[:P.n]]
            vmin[0] = min(vmin[0], float((P.vol[:P.n] / cv).min()))
    run(sc, on_step=hook)
    assert w.pmax <= 4 * 4 * 40 * 40
    assert vmin[0] > 1e-14
