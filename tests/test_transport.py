"""Particles carry interfaces in 2D (docs/method.md, "Particles as boxes"): exact
translation at every Courant number, rotation without lag, a reversing deformation brought
back, each material's volume kept -- against grid-only beside it."""
import json

import numpy as np
import pytest

from helpers import cli, shared_run

ROUND = 1e-12


@pytest.mark.parametrize("cfl", [0.5, 0.25, 0.1])
def test_cross_translation_is_exact_at_every_courant_number(cfl):
    # seed problem 1 at 60^2, one particle per cell: each box crosses a face with exactly the
    # face's volume flux (its part beyond the face is the flux of a uniform velocity), and the
    # pieces of one box join again -- the exact field to round-off, and no interior cell of
    # the cross polluted by the light material
    r = shared_run("cross", method="mpm", cfl=cfl)  # (checked after every step)
    g = r.state.geom
    from mmpc.cases import prepare
    ex = prepare("cross").module.exact_fraction(g, r.state.t)
    vf = r.state.vf[(1,) + g.interior]
    print(f"cross cfl {cfl}: L1(vf) {r.summary['errors']['L1_vf']:.2e}")
    assert r.summary["errors"]["L1_vf"] <= ROUND
    assert not np.any((ex >= 1.0 - ROUND) & (vf < 1.0 - 1e-6))


OFF_FACE = 1e-10  # the cross off the faces: see the test


@pytest.mark.parametrize("ppc", [1, 4])
@pytest.mark.parametrize("n", [50, 70, 100])
@pytest.mark.parametrize("cfl", [0.5, 0.25, 0.1])
def test_cross_translation_is_exact_where_its_edges_fall_inside_cells(n, cfl, ppc):
    # at 50^2, 70^2 and 100^2 the cross's edges (multiples of 0.2 shifted by u t) cut cells.
    # The seeding gives each part-filled cell the exact sub-cell boxes of the arms, a split
    # cuts a box along the face, and the merge re-partitions one state's boxes into the
    # fewest slabs with the same volume and the same edges (docs/method.md, "Merging"): no
    # step smears, and the error is the edge positions' round-off, ~1e-13 after the 100-700
    # steps. The bound is the target 1e-10 (docs/decisions.md, "A merge that changes
    # neither shape nor state": at the concave corners round-off is still amplified, to
    # 7e-11 at 100^2, cfl 0.1, ppc 4). L1_vf is relative to the cross's area (7.36): 1e-10
    # of it is far under a thousandth of one cell at 100^2 (2e-6), so any smearing fails it
    r = shared_run("cross", method="mpm", cfl=cfl, nx=n, ny=n, ppc=ppc)
    grid_err = shared_run("cross", method="grid", cfl=cfl, nx=n, ny=n).summary["errors"]
    err = r.summary["errors"]["L1_vf"]
    print(f"cross {n}^2 cfl {cfl} ppc {ppc}: MPM L1(vf) {err:.2e}, grid {grid_err['L1_vf']:.2e}")
    assert err <= OFF_FACE
    assert grid_err["L1_vf"] > 1e3 * OFF_FACE  # the set-up is one the grid cannot carry


def vortex(method, n, cfl, **kw):
    return shared_run("vortex", method=method, nx=n, ny=n, cfl=cfl, **kw).summary["errors"]


def check_vortex(n, cfl):
    # one revolution of the disc (r = 0.15, 4 particles per cell). E: the boxes' edges on a
    # circle are a staircase of a 16th of a cell (the seeding), so E starts at ~0.005 and the
    # merges of pieces that no longer form a box smear a little more each revolution: the
    # required E <= 0.05 has room for that, not for a lag. Lag: the move is second order
    # and splits and merges keep sum V x, so the centroid turns with the flow; the required
    # bound 0.005 rad is 1/40 of a cell at 50^2 (the radius is 12.5 cells). Grid-only, whose
    # interface smears over cells, at least 2.5 times worse.
    mpm = vortex("mpm", n, cfl)
    grid = vortex("grid", n, cfl)
    print(f"vortex {n}^2 cfl {cfl}: MPM E {mpm['E_vf']:.4f} lag {mpm['centroid_lag']:.5f}; "
          f"grid E {grid['E_vf']:.4f} lag {grid['centroid_lag']:.5f}")
    assert mpm["E_vf"] <= 0.05
    assert abs(mpm["centroid_lag"]) <= 0.005
    assert mpm["E_vf"] * 2.5 <= grid["E_vf"]
    return mpm


@pytest.mark.parametrize("cfl", [0.5, pytest.param(0.1, marks=pytest.mark.slow)])
def test_rotation_without_lag(cfl):
    check_vortex(50, cfl)


@pytest.mark.slow
@pytest.mark.parametrize("cfl", [0.5, 0.25, 0.1])
def test_rotation_without_lag_100(cfl):
    check_vortex(100, cfl)


@pytest.mark.slow
def test_rotation_error_falls_with_resolution():
    e = [vortex("mpm", n, 0.5)["E_vf"] for n in (50, 100, 200)]
    print("vortex E at 50, 100, 200:", e, "orders", np.log2(e[0] / e[1]), np.log2(e[1] / e[2]))
    assert e[0] > e[1] > e[2]


def test_pic_keeps_each_materials_volume_in_rotation():
    # classical PIC moves whole particles, so cells hold lumps of them; their volumes are
    # kept (a crowded cell holds them denser), so the dye's volume is the disc's to the
    # painting's sampling (1e-4 of it) and the lumps show as noise, not as a loss
    r = shared_run("vortex", method="pic", nx=50, ny=50, cfl=0.5)
    s, g = r.state, r.state.geom
    vol = float(np.sum(s.vf[(1,) + g.interior] * g.vol[g.interior]))
    print(f"PIC dye volume after a revolution / the disc's: {vol / (np.pi * 0.15 ** 2):.5f}")
    assert abs(vol / (np.pi * 0.15 ** 2) - 1) <= 0.01


def deform(method, n, period):
    return shared_run("deform", method=method, nx=n, ny=n, period=period).summary["errors"]


def test_reversing_deformation_comes_back():
    # T = 2 (a moderate stretch): the particles follow their paths to second order, so the
    # disc comes back; grid-only's interface smears while it is stretched
    for n in (32, 64):
        m, g = deform("mpm", n, 2.0), deform("grid", n, 2.0)
        print(f"deform T 2 {n}^2: MPM {m['L1_vf_area']:.2e} grid {g['L1_vf_area']:.2e}")
        assert m["L1_vf_area"] < g["L1_vf_area"]


@pytest.mark.slow
def test_reversing_deformation_beside_plic():
    # T = 8 (the filament thinner than a cell): MPM below grid-only at every resolution, and
    # below the published PLIC figures (Rider & Kothe 1998) -- the particles hold the filament
    from mmpc.cases import prepare
    RIDER_KOTHE_T8 = prepare("deform").module.RIDER_KOTHE_T8
    for n in (32, 64, 128):
        m, g = deform("mpm", n, 8.0), deform("grid", n, 8.0)
        print(f"deform T 8 {n}^2: MPM {m['L1_vf_area']:.2e} grid {g['L1_vf_area']:.2e} "
              f"PLIC {RIDER_KOTHE_T8[n]:.2e}")
        assert m["L1_vf_area"] < g["L1_vf_area"]
        assert m["L1_vf_area"] < RIDER_KOTHE_T8[n]


def test_rotation_runs_with_every_method(tmp_path):
    for method in ("grid", "pic", "mpm"):
        code, _, err = cli("run", "vortex", "--method", method, "--set", "nx=20", "--set",
                           "ny=20", "--set", "t_end=0.05", "--out", str(tmp_path / method),
                           "--quiet")
        assert code == 0, err
        s = json.loads((tmp_path / method / "summary.json").read_text())
        assert s["method"] == method and s["complete"] and s["t"] == 0.05
