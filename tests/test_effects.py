"""Scenes switch effects on; the engine runs only the stages they need."""
import numpy as np

from helpers import cli, explain, shared_run


def test_pure_advection_is_inferred_and_skips_gas_dynamics():
    why, stages = explain("translate")
    assert "gas dynamics off" in why and "inferred" in why
    for s in ("eos_viscosity_dt", "pdv_predict", "accelerate", "pdv_correct", "advect_mom_x"):
        assert s not in stages
    assert "advect_cells_x" in stages and "face_fluxes" in stages


def test_shock_problems_keep_gas_dynamics():
    for case in ("sod", "shock1d", "blast", "noh"):
        why, stages = explain(case)
        assert "gas dynamics on" in why, case
        assert "accelerate" in stages and "pdv_correct" in stages


def test_skipping_is_exact_to_round_off():
    off = shared_run("translate")
    on = shared_run("translate", gas_dynamics="on")
    for m in ("grid", "mpm"):  # with particles too: skipping the stages changes nothing
        a = shared_run("cross", method=m).state.rho
        b = shared_run("cross", method=m, gas_dynamics="on").state.rho
        assert np.max(np.abs(a - b)) <= 1e-12 * 10, m
    assert off.summary["effects"]["gas_dynamics"] is False
    assert on.summary["effects"]["gas_dynamics"] is True
    assert off.summary["steps"] == on.summary["steps"]
    a = off.state.rho[off.state.geom.interior]
    b = on.state.rho[on.state.geom.interior]
    # forced on, p = q = 0 gives zero forces; the momentum remap returns the uniform velocity up
    # to round-off, so densities differ by round-off only (10 = the density scale)
    assert np.max(np.abs(a - b)) <= 1e-12 * 10
    names_off = {s["name"] for s in off.summary["stages"]}
    assert "accelerate" not in names_off and "advect_mom_x" not in names_off


def test_translated_square_grid_error_and_bounds():
    r = shared_run("translate")
    e = r.summary["errors"]
    print(e)
    # uniform advection by a conservative, limited remap: no new extrema (bounds 1 and 10, to
    # round-off), and the square is smeared but not lost (mass through the sides is booked)
    assert e["max_overshoot"] <= 1e-12 and e["max_undershoot"] <= 1e-12
    assert 0 < e["L1_density"] < 1.0
    m = r.summary["materials"][0]
    booked = m["mass0"] - sum(m["mass_out"].values())
    assert abs(m["mass"] / booked - 1) <= 1e-12


def test_seed_cases_have_different_stage_sets_pinned():
    sets = {c: explain(c)[1] for c in ("cross", "shock1d", "blast", "shell")}
    cells = "halo_cells: rho, e, vf, rho_m, e_m"
    assert sets["cross"] == ["advection_dt", "face_fluxes", "particles_move",
                             "halo_particles_x: particles", "particle_sweep_x", "book_x", cells,
                             "halo_particles_y: particles", "particle_sweep_y", "book_y", cells,
                             "particles_merge", "particles_count"]
    for c in ("shock1d", "blast", "shell"):
        s = sets[c]
        assert s[:6] == ["eos_viscosity_dt", "pdv_predict", "halo_p_q: p, q", "accelerate",
                         "halo_nodes: ux1, uy1", "particles_move"]
        assert "particles_thermo" in s and "particle_sweep_x" in s and "advect_mom_y" in s
    assert len({tuple(v) for v in sets.values()}) >= 2
    # no particle stage under --method grid; the band adds its stage
    grid = explain("shell", "--method", "grid")[1]
    assert not [s for s in grid if "particle" in s]
    assert "advect_materials_x" in grid
    band = explain("shell", "--particles", "band")[1]
    assert "particles_band" in band
    one = explain("sod")[1]
    assert "advect_cells_x" in one and "advect_materials_x" not in one  # one material: no mm


def test_inconsistent_scenes_are_refused():
    code, _, err = cli("run", "shock1d", "--particles", "band", "--explain")
    assert code == 2 and "band coverage needs an interface" in err
