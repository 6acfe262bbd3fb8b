"""Sod's shock tube against the exact Riemann solution."""
import numpy as np
import pytest

from helpers import shared_run


@pytest.fixture(scope="module")
def sod_errors():
    return {(order, n): shared_run("sod", nx=n, remap_order=order).summary["errors"]["L1_density"]
            for order in (1, 2) for n in (100, 200, 400)}


def test_sod_converges(sod_errors):
    for order in (1, 2):
        e = [sod_errors[(order, n)] for n in (100, 200, 400)]
        assert e[0] > e[1] > e[2]
        p = np.log2(e[1] / e[2])
        print(f"remap order {order}: L1 {e}, observed order {p:.2f}")
        # a shock tube with a contact and a shock converges at order 1 in L1 at best (the
        # discontinuities dominate); anything clearly above 1/2 is a working scheme
        assert 0.5 < p < 1.3


def test_sod_second_order_remap_beats_donor_cell(sod_errors):
    assert sod_errors[(2, 200)] < sod_errors[(1, 200)]
    # the class of scheme reaches 0.006 at 200 cells (measured 0.0025, docs/verification.md);
    # a good Godunov code ~0.003
    assert sod_errors[(2, 200)] <= 0.006


def test_sod_x_and_y_agree_to_round_off():
    rx = shared_run("sod", nx=200, ny=2, direction="x")
    ry = shared_run("sod", nx=2, ny=200, direction="y")
    gx, gy = rx.state.geom, ry.state.geom
    ax = rx.state.rho[gx.interior]
    ay = ry.state.rho[gy.interior].T
    # the two sweeps are transposes of each other; sums may group differently: round-off only
    assert np.max(np.abs(ax - ay)) < 1e-12
    assert rx.summary["steps"] == ry.summary["steps"]


def test_closed_box_conserves_mass_and_energy():
    r = shared_run("sod", nx=100)
    m = r.summary["materials"][0]
    assert abs(m["mass"] / m["mass0"] - 1) <= 1e-12
    # planar Lagrangian step is compatible (midpoint PdV with the accelerating forces) and the
    # remap returns the kinetic energy it dissipates: total energy to round-off
    drift = r.summary["total_energy"] / r.summary["total_energy0"] - 1
    print(f"Sod total energy drift {drift:.2e}")
    assert abs(drift) <= 1e-12
