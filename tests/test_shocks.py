"""Seed problem 2, Noh, Sedov in r-z: shock positions and states against exact solutions."""
import numpy as np
import pytest

from helpers import shared_run
from mmpc.exact import Noh


def test_seed_problem_2_shock_position_and_state():
    e = shared_run("shock1d").summary["errors"]
    dx = 0.5
    assert abs(e["shock_position"] - 40.0) <= dx  # within one cell of the exact x = 40
    assert e["post_shock_density_mean"] == pytest.approx(2.0, rel=0.02)


def test_noh_planar_post_shock_density():
    r = shared_run("noh", nx=100)
    e = r.summary["errors"]
    # 4 within 5 % away from the wall-heating zone (the bound in docs/verification.md)
    assert e["post_shock_density"] == pytest.approx(4.0, rel=0.05)


def noh_spherical_plateau(n):
    """Spherical Noh (r-z, n^2 cells, t = 0.6, exact shock at r_s = 0.2): the cells with
    0.5 r_s < r < 0.8 r_s, where the exact density is 64 (4 x 16 ahead of the shock)."""
    r = shared_run("noh", geometry="axisymmetric", nx=n, ny=n)
    s, g = r.state, r.state.geom
    X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])
    rad = np.hypot(X, Y)
    exact = Noh(gamma=5.0 / 3.0, nu=3)
    rs = exact.shock_speed * s.t
    assert exact.post_shock_density == pytest.approx(64.0) and rs == pytest.approx(0.2)
    return s.rho[g.interior][(rad > 0.5 * rs) & (rad < 0.8 * rs)]


def test_noh_spherical_post_shock_density_converges_to_64():
    # The exact post-shock state is uniform, rho = 64. A shock-capturing scheme falls short of
    # it from below: its viscosity heats the gas at the centre (wall heating, Noh 1987), an
    # entropy error that does not shrink at the origin but whose reach does, and heats the
    # converging gas as it is compressed towards the shock; more entropy, less compression, so
    # the density is under 64 and nowhere above it (a shock compresses an ideal gas by at most
    # (g + 1) / (g - 1) = 4). The plateau is taken clear of the centre (r > 0.5 r_s: 6 cells
    # at 60^2) and of the captured front (r < 0.8 r_s: the front is ~3 cells wide and sits at
    # ~1.05 r_s, 12 cells at 60^2). Both errors are first order in dx at best, so the deficit
    # 64 - rho falls from 60^2 to 120^2 at an order above 1/2 (a working scheme, as for Sod)
    # and not above 1.3 (faster than first order at a shock would be a coincidence).
    # (Measured: plateau means 35.6 and 47.9, order 0.82; the deficit is still a quarter at
    # 120^2 and 20 % at 160^2.)
    coarse, fine = noh_spherical_plateau(60), noh_spherical_plateau(120)
    print(f"spherical Noh plateau: 60^2 {coarse.mean():.2f} [{coarse.min():.2f}, "
          f"{coarse.max():.2f}], 120^2 {fine.mean():.2f} [{fine.min():.2f}, {fine.max():.2f}]")
    assert coarse.max() < 64.0 and fine.max() < 64.0
    assert coarse.min() > 0
    p = np.log2((64.0 - coarse.mean()) / (64.0 - fine.mean()))
    assert 0.5 < p < 1.3, p


@pytest.fixture(scope="module")
def blast():
    return shared_run("blast", method="grid")


def test_sedov_rz_shock_radius(blast):
    e = blast.summary["errors"]
    print({k: round(v, 4) for k, v in e.items()})
    assert abs(e["shock_radius_rel_error"]) <= 0.03  # within 3 % of exact Sedov
    # the half-maximum crossing brackets the shock from outside (front smeared ~3 cells)
    assert e["shock_radius_half_max"] > e["shock_radius_exact"] > 0.95 * e["shock_radius"]


def test_sedov_rz_spherical_symmetry(blast):
    e = blast.summary["errors"]
    # peak radius is a cell centre: its spread over angle can't be below ~1 cell / R = 0.046;
    # allow two cells. The interpolated half-maximum radius resolves far finer: 3 %.
    assert e["shock_radius_spread"] <= 2 * 0.1 / e["shock_radius_exact"]
    assert e["shock_radius_half_max_spread"] <= 0.03


def test_sedov_rz_mass_and_energy(blast):
    m = blast.summary["materials"][0]
    assert abs(m["mass"] / m["mass0"] - 1) <= 1e-12  # outflow sides never reached
    drift = blast.summary["total_energy"] / blast.summary["total_energy0"] - 1
    print(f"Sedov r-z total energy drift {drift:.3%}")
    # area-weighted r-z momentum is not compatible with the true-volume PdV: energy is not
    # conserved to round-off in r-z. Bound what we measure (-5.6 % at 200^2) with margin.
    assert abs(drift) <= 0.08
