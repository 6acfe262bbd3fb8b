"""Several materials in one cell: fractions, equal divergence, void, the concentration method."""
import numpy as np
import pytest

from helpers import booked_mass_error, shared_run

MASS_TOL = 1e-12  # conservative flux form: round-off only


def checked(name, method=None, **params):
    """The session's run of the case, checked with the invariants after every step."""
    return shared_run(name, method=method, **params)


def test_two_material_sod_against_exact():
    r = checked("sod2")
    e = r.summary["errors"]
    print(e)
    assert booked_mass_error(r.summary) <= MASS_TOL
    # the exact solution has a different gamma on each side; the scheme class reaches 0.006
    # at 200 cells on Sod (tests/test_sod.py); the interface is now a material boundary as well
    assert e["L1_density"] <= 0.006
    assert abs(e["contact_position"] - e["contact_position_exact"]) <= 1.0 / 200
    assert e["mixed_cells"] <= 2  # the contact stays one or two cells wide


def test_translated_square_stays_sharp_and_in_equilibrium():
    r = checked("square")
    e = r.summary["errors"]
    print(e)
    assert booked_mass_error(r.summary) <= MASS_TOL
    # after crossing 35 cells: a sharp interface has about one mixed cell per interface cell
    # along an edge it crosses at an angle; 0.85 measured, bound 1.5
    assert e["mixed_cells_per_interface_cell"] <= 1.5
    # equal pressures and one velocity: each material keeps its own density and energy, so P
    # and u stay uniform to round-off (no spurious pressure at the contact)
    assert e["velocity_deviation"] <= 1e-12
    assert e["pressure_deviation"] <= 1e-12


def test_cross_grid_only_is_monotone_and_reports_its_error():
    r = checked("cross", method="grid")
    e = r.summary["errors"]
    print(f"cross grid-only L1(rho) = {e['L1_density']:.4f}, L1(vf) = {e['L1_vf']:.4f}")
    assert r.summary["effects"]["gas_dynamics"] is False
    assert booked_mass_error(r.summary) <= MASS_TOL
    assert e["density_min"] >= 1 - 1e-12 and e["density_max"] <= 10 + 1e-12
    assert 0 < e["L1_density"] < 0.2  # smeared, not lost (0.078 measured)


def test_two_material_blast_shock_radius():
    r = checked("blast", method="grid")
    e = r.summary["errors"]
    print({k: round(v, 4) for k, v in e.items()})
    assert abs(e["shock_radius_rel_error"]) <= 0.03
    for m in r.summary["materials"]:
        assert abs(m["mass"] / m["mass0"] - 1) <= MASS_TOL


@pytest.fixture(scope="module")
def shell():
    return checked("shell", method="grid")


def test_shell_peak_mean_gas_density(shell):
    d = shell.summary["diagnostics"]
    print(f"shell 110^2: max mean gas density {d['max_mean_gas_density']:.3f} at "
          f"t = {d['t_max_mean_gas_density']:.4f} (paper grid 16.49 at 0.369, 1D ~25)")
    # under-resolved at 110^2, the peak falls short of the converged 1D ~25 (the gas ends at a
    # radius of ~0.2, 20 cells): 12.7, below the paper's 16.49 since the gas and the shell are
    # painted without void between them (docs/decisions.md, "Painting"; it was 20.2 with the
    # void); at least 0.4 of the converged compression, and at the paper's time +- 5 %
    assert 0.4 * 25.0 <= d["max_mean_gas_density"] <= 25.0
    assert abs(d["t_max_mean_gas_density"] - 0.369) <= 0.05 * 0.369


def test_shell_conserves_each_material_and_void_stays_empty(shell):
    mats = {m["name"]: m for m in shell.summary["materials"]}
    for name in ("gas", "shell"):
        assert abs(mats[name]["mass"] / mats[name]["mass0"] - 1) <= MASS_TOL
    assert mats["void"]["mass"] == 0.0
    g = shell.state.geom
    assert np.all(shell.state.rho_m[(2,) + g.interior] == 0.0)


@pytest.mark.slow
def test_shell_converges_towards_the_1d_value():
    d110 = checked("shell", method="grid").summary["diagnostics"]["max_mean_gas_density"]
    d220 = checked("shell", method="grid", nx=220,
                   ny=220).summary["diagnostics"]["max_mean_gas_density"]
    print(f"max mean gas density: 110^2 {d110:.3f}, 220^2 {d220:.3f}, 1D ~25")
    # closer to the converged ~25 at the finer grid (measured 12.67 and 19.58)
    assert d110 < d220 and abs(d220 - 25.0) < abs(d110 - 25.0)


def test_inflow_needs_a_material_when_there_are_several():
    from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material,
                      Region, Scene, SceneError)
    with pytest.raises(SceneError, match="inflow needs its material"):
        Scene(grid=Grid(0, 1, 0, 1, 4, 4),
              materials=[Material("a", IdealGas(1.4)), Material("b", IdealGas(1.4))],
              regions=[Region(Everywhere(), "a", 1.0)], control=Control(t_end=1.0),
              boundaries=Boundaries(left=Boundary("inflow", rho=1.0)))
