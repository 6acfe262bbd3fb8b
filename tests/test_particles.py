"""Marker particles: the monotone particle method's rules on hand-made grids, exactness of 1D
advection, conservation cell by cell, and the comparison with classical PIC."""
import numpy as np
import pytest

from conftest import run_case
from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material, Particles,
                  Rect, Region, Scene)
from mmpc.checks import invariants
from mmpc.driver import Hydro
from mmpc.state import G

ROUND = 1e-12  # volumes and masses move by sums of a few terms: round-off only


def line(heavy=(1.0, 2.0), n=3, ppc=1, u=1.0, **part):
    """n unit cells in a row; heavy (on particles) over `heavy` (an interval or a list of them),
    light grid material elsewhere."""
    inflow = Boundary("inflow", material="light", rho=1.0, velocity=(u, 0.0))
    spans = heavy if isinstance(heavy, list) else [heavy]
    sc = Scene(grid=Grid(0.0, float(n), 0.0, 1.0, n, 1),
               materials=[Material("light", IdealGas(1.4)), Material("heavy", IdealGas(1.4))],
               regions=[Region(Everywhere(), "light", 1.0, velocity=(u, 0.0))]
               + [Region(Rect(a, b, -1, 2), "heavy", 10.0, velocity=(u, 0.0)) for a, b in spans],
               control=Control(t_end=10.0),
               boundaries=Boundaries(left=inflow, right="outflow", bottom="wall", top="wall"),
               particles=Particles(method=part.pop("method", "mpm"), materials=("heavy",),
                                   ppc=ppc, lattice=(ppc, 1), **part))
    return Hydro(sc)


def heavy_volumes(h):
    s = h.state
    return (s.vf[1, G, G:G + s.geom.nx] * s.geom.vol[G, G:G + s.geom.nx])


def parts(h):
    P = h.part
    n = P.n
    o = np.argsort(P.x[:n])
    return [dict(x=P.x[j], cell=P.pi[j] - G, vol=P.vol[j], id=P.pid[j], lin=P.lin[j])
            for j in o]


def test_dV_negative_splits_the_crossing_particle():
    # one particle at x = 1.5 moves 0.6 to 2.1: it crosses x = 2 carrying 1.0 while the face's
    # flux is 0.6 -> mother (0.6) over at her position, daughter (0.4) stays, on the face
    h = line()
    h.step(0.6)
    p = parts(h)
    assert len(p) == 2
    d, m = p
    assert m["cell"] == 2 and m["x"] == pytest.approx(2.1) and m["vol"] == pytest.approx(0.6)
    assert d["cell"] == 1 and d["x"] == 2.0 and d["vol"] == pytest.approx(0.4)
    assert d["lin"] == m["id"] and m["lin"] == -1
    assert heavy_volumes(h) == pytest.approx([0.0, 0.4, 0.6], abs=ROUND)


def test_dV_positive_splits_the_particle_nearest_the_face():
    # the particle at 1.2 moves to 1.5, not crossing; the face x = 2 passes 0.3 out of a cell
    # of pure heavy: the particle is split, its daughter (0.3) goes over, onto the face
    h = line(heavy=(1.0, 2.0))
    h.part.x[0] = 1.2
    h.step(0.3)
    p = parts(h)
    assert len(p) == 2
    m, d = p
    assert m["cell"] == 1 and m["x"] == pytest.approx(1.5) and m["vol"] == pytest.approx(0.7)
    assert d["cell"] == 2 and d["x"] == 2.0 and d["vol"] == pytest.approx(0.3)
    assert d["lin"] == m["id"]
    assert heavy_volumes(h) == pytest.approx([0.0, 0.7, 0.3], abs=ROUND)


def test_daughter_merges_back_with_her_mother():
    # continue: the mother crosses x = 2 (carrying 0.7, flux 0.6: she splits again) and meets
    # her daughter in cell 2: they merge at the mother's position; the new daughter (0.1) stays
    h = line(heavy=(1.0, 2.0))
    h.part.x[0] = 1.2
    h.step(0.3)
    mother_id = parts(h)[0]["id"]
    h.step(0.6)
    p = parts(h)
    assert len(p) == 2
    d, m = p
    assert m["cell"] == 2 and m["id"] == mother_id and m["x"] == pytest.approx(2.1)
    assert m["vol"] == pytest.approx(0.9)  # 0.3 (daughter) + 0.6 (mother's share)
    assert d["cell"] == 1 and d["vol"] == pytest.approx(0.1) and d["lin"] == mother_id
    assert heavy_volumes(h) == pytest.approx([0.0, 0.1, 0.9], abs=ROUND)


def test_priority_rule_acceptor_pure_in_the_donor_material():
    # trailing edge: cell 1 holds light [1, 1.5] and heavy [1.5, 2] on one particle (seeded at
    # 1.5); cell 2 is pure heavy, cell 0 light. The particle moves 0.3, not crossing x = 2, and
    # the face passes 0.3: the acceptor is pure in heavy, which the donor holds and its far
    # side does not -> heavy goes first (split), not the light behind it
    h = line(heavy=(1.5, 3.0), n=3)
    h.step(0.3)
    # heavy now [1.8, 3.3]: 0.2 left in cell 1, cell 2 full (what passed x = 3 left the grid)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.2, 1.0], abs=ROUND)


def test_a_particle_material_in_the_acceptor_goes_before_a_grid_material_that_is_not():
    # heavy [0.7, 1], light [1, 1.5], heavy [1.5, 3]: cell 1 holds light and heavy on one
    # particle (put at 1.6), cell 2 is pure heavy, and cell 0 (cell 1's far side) holds 0.3 of
    # heavy on a particle at its centre, 0.85 (it crosses x = 1 whole, carrying the face's 0.3),
    # so the priority rule (far side empty) does not fire at x = 2. That face passes 0.3 and
    # cell 1's particle (to 1.9) does not cross: heavy is in the acceptor and less than half of
    # the far side (Particles.front_far), so it fills the flux by splitting before the light,
    # which is not in the acceptor (the concentration method's order). Exact after the shift:
    # heavy [1, 1.3] and [1.8, 3.3], so cell 0 holds none, cell 1 0.5, cell 2 stays pure heavy --
    # light leaking into the body this way was the small-Courant defect of the 2D square
    h = line(heavy=[(0.7, 1.0), (1.5, 3.0)], n=3)
    P = h.part
    for j in range(P.n):
        P.x[j] = {0: 0.85, 1: 1.6}.get(P.pi[j] - G, P.x[j])
    h.step(0.3)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.5, 1.0], abs=ROUND)
    d = [p for p in parts(h) if p["cell"] == 2 and p["x"] == 2.0]
    assert len(d) == 1 and d[0]["vol"] == pytest.approx(0.3) and d[0]["lin"] >= 0


def test_no_priority_when_the_material_is_also_behind():
    # cell 0: light [0, .5] behind heavy [.5, 1]; cell 1 pure light, inflow of light: light is
    # on both sides, so it has no priority; the heavy particle (to 1.65) crosses whole and
    # light fills the rest: heavy [1.2, 1.7] is all in cell 1, as exactly as it should be
    h = line(heavy=(0.5, 1.0), n=3)
    h.part.x[0] = 0.95
    h.step(0.7)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.5, 0.0], abs=ROUND)


@pytest.mark.parametrize("ppc", [1, 2, 4])
def test_1d_advection_on_particles_is_exact(ppc):
    r = run_case("slab", method="mpm", ppc=ppc, on_step=invariants)
    e = r.summary["errors"]
    # the §4 rules move exactly the face's volume flux of the slab: exact field to round-off
    assert e["max_vf_error"] <= ROUND, e


def test_1d_pic_is_not_exact():
    e = run_case("slab", method="pic", ppc=2).summary["errors"]
    assert e["max_vf_error"] > 0.05  # whole particles jump: volume per cell is lumpy


def test_conservation_cell_by_cell_and_particle_energy():
    r = run_case("cross", method="mpm", on_step=invariants)
    s, P = r.state, r.hydro.part
    g = s.geom
    n = P.n
    V = np.zeros_like(s.rho)
    M = np.zeros_like(s.rho)
    E = np.zeros_like(s.rho)
    np.add.at(V, (P.pk[:n], P.pi[:n]), P.vol[:n])
    np.add.at(M, (P.pk[:n], P.pi[:n]), P.rho[:n] * P.vol[:n])
    np.add.at(E, (P.pk[:n], P.pi[:n]), P.rho[:n] * P.vol[:n] * P.e[:n])
    I = g.interior
    Vc = (s.vf[1] * g.vol)[I]
    assert np.max(np.abs(V[I] - Vc)) <= ROUND * g.vol[I].max()  # V_xi = sum V_p in every cell
    assert np.max(np.abs(M[I] - (s.vf[1] * s.rho_m[1] * g.vol)[I])) <= ROUND * 10
    assert np.max(np.abs(E[I] - (s.vf[1] * s.rho_m[1] * s.e_m[1] * g.vol)[I])) <= ROUND
    for m in r.summary["materials"]:
        booked = m["mass0"] - sum(m["mass_out"].values())
        assert abs(m["mass"] - booked) <= ROUND * m["mass0"]


def test_cross_mpm_is_monotone_and_beats_grid_pic_overshoots():
    grid = run_case("cross", method="grid").summary["errors"]
    mpm = run_case("cross", method="mpm").summary["errors"]
    pic = run_case("cross", method="pic").summary["errors"]
    ratio = mpm["L1_density"] / grid["L1_density"]
    print(f"cross L1(rho): grid {grid['L1_density']:.4f}, MPM {mpm['L1_density']:.4f} "
          f"(ratio {ratio:.2f}), PIC {pic['L1_density']:.4f}; PIC range "
          f"[{pic['density_min']:.3f}, {pic['density_max']:.3f}]")
    assert 1 - ROUND <= mpm["density_min"] and mpm["density_max"] <= 10 * (1 + ROUND)
    assert ratio < 0.5  # measured 0.32: not the paper's "exact" in 2D (METHOD.md: 2D is not)
    assert pic["density_max"] > 10.1 and pic["density_min"] < 0.9  # PIC's non-monotonicity


def test_momentum_correction_guard_at_rest():
    # everything at rest: particle momentum is 0 in every cell, lambda is undefined -> 1
    h = line(u=0.0)
    for _ in range(3):
        h.step(0.1)
    assert np.all(np.isfinite(h.part.x[:h.part.n]))
    assert parts(h)[0]["x"] == pytest.approx(1.5)


def per_cell_max(h):
    P = h.part
    n = P.n
    key = (P.pk[:n].astype(np.int64) * 100000 + P.pi[:n]) * 8 + P.mat[:n]
    return int(np.bincount(np.unique(key, return_inverse=True)[1]).max()) if n else 0


def test_shock1d_mpm_close_to_grid_and_quieter_than_pic():
    grid = run_case("shock1d", method="grid").summary["errors"]
    mpm = run_case("shock1d", method="mpm", on_step=invariants).summary
    pic = run_case("shock1d", method="pic").summary["errors"]
    e = mpm["errors"]
    print(f"shock1d: L1 grid {grid['L1_density']:.3f} MPM {e['L1_density']:.3f} PIC "
          f"{pic['L1_density']:.3f}; oscillation MPM {e['post_shock_oscillation']:.3f} "
          f"PIC {pic['post_shock_oscillation']:.3f}; particles {mpm['particles']}")
    assert abs(e["shock_position"] - 40.0) <= 0.5  # one cell
    assert e["L1_density"] < pic["L1_density"]
    assert e["post_shock_oscillation"] < pic["post_shock_oscillation"]
    assert e["L1_density"] < 1.5 * grid["L1_density"]  # close to the second-order grid method
    m = mpm["materials"][0]
    assert abs(m["mass"] - (m["mass0"] - sum(m["mass_out"].values()))) <= ROUND * m["mass"]


def test_shell_mpm_particles_fall_and_stay_under_the_cap():
    seen, counts = [], []

    def hook(h):
        invariants(h)
        seen.append(per_cell_max(h))
        counts.append((h.state.t, h.part.n))

    r = run_case("shell", method="mpm", on_step=hook)
    d, p = r.summary["diagnostics"], r.summary["particles"]
    print(f"shell MPM 110^2: max mean gas density {d['max_mean_gas_density']:.3f} at "
          f"t = {d['t_max_mean_gas_density']:.4f} (paper MPM 16.03 at 0.368); particles {p}")
    # the paper: the count "constantly decreases because both materials are compressed". The
    # first steps split the 1-per-cell lattice of the moving shell (8092 -> ~13700 by t = 0.05);
    # then the count stays level within the merging's noise (measured +-1 %, 13600 -> 13738 ->
    # 13689) while the shell converges, and falls as both materials compress: at the peak it is
    # below half its maximum (measured 6499 of 14372). Asserted: no sample from t = 0.1 to the
    # peak more than 2 % above the one at t = 0.1, and the last below half the maximum. The
    # rebound's expansion splits again afterwards.
    t_peak = d["t_max_mean_gas_density"]
    ts, ns = np.array(counts).T
    samples = [ns[np.searchsorted(ts, t)] for t in np.linspace(0.1, t_peak, 11)]
    assert max(samples) <= 1.02 * samples[0], samples
    assert samples[-1] < 0.5 * max(ns), samples
    assert max(seen) <= 4  # the scene's cap: never more than 4 of a material in a cell
    for m in r.summary["materials"][:2]:
        assert abs(m["mass"] / m["mass0"] - 1) <= ROUND


def test_shell_mpm_peak_against_grid_and_the_paper():
    # Measured at 110^2 over cfl 0.45 / 0.5 / 0.55 (bench/merging.py): MPM 17.63 / 16.55 / 17.72,
    # grid-only 20.19 / 20.19 / 20.17. The paper: MPM 16.03 at t = 0.368, grid 16.49 at 0.369,
    # the converged 1D peak ~25. Our grid-only lies 22 % above the paper's (the gas-dynamic stage
    # both methods share), our MPM 10 % above its; MPM / grid is 0.873 against the paper's 0.972.
    # Under-resolved runs fall short of the converged 25, so the paper's figure is a floor (as
    # in grid-only's test). Asserted: every MPM peak above 0.95 x 16.03 and below 25; MPM / grid
    # (medians over three step sizes) in [0.85, 1] -- MPM close to grid-only as in the paper
    # (the small-volume merge at 0.01 / 0.005 gives 0.77 / 0.52, the rule before the acceptor
    # classes 0.81); the peak's time within 5 % of the paper's.
    cfls = (0.45, 0.5, 0.55)
    mpm = [run_case("shell", method="mpm", cfl=c).summary["diagnostics"] for c in cfls]
    grid = [run_case("shell", method="grid", cfl=c).summary["diagnostics"] for c in cfls]
    peaks = [d["max_mean_gas_density"] for d in mpm]
    ratio = np.median(peaks) / np.median([d["max_mean_gas_density"] for d in grid])
    print("shell MPM peaks (cfl 0.45, 0.5, 0.55):", peaks, f"MPM / grid {ratio:.4f}")
    assert 0.85 <= ratio <= 1.0
    assert all(0.95 * 16.03 <= p < 25.0 for p in peaks)
    assert all(abs(d["t_max_mean_gas_density"] / 0.368 - 1) <= 0.05 for d in mpm)


def test_blast_mpm_radius_and_symmetry():
    grid = run_case("blast", method="grid", nx=100, ny=100, size=10.0).summary["errors"]
    r = run_case("blast", method="mpm", nx=100, ny=100, size=10.0, on_step=invariants)
    e, p = r.summary["errors"], r.summary["particles"]
    print(f"blast MPM 100^2: radius error {e['shock_radius_rel_error']:+.3%}, spread "
          f"{e['shock_radius_half_max_spread']:.3%} (grid {grid['shock_radius_half_max_spread']:.3%})"
          f"; particles {p}")
    assert abs(e["shock_radius_rel_error"]) <= 0.03
    # spherical symmetry not much worse than grid-only: half-maximum spread within 1.5x + 1 %
    assert e["shock_radius_half_max_spread"] <= 1.5 * grid["shock_radius_half_max_spread"] + 0.01
    for m in r.summary["materials"]:
        assert abs(m["mass"] / m["mass0"] - 1) <= ROUND


def square_l1(cfl):
    import dataclasses
    from mmpc import cases, run
    from mmpc.scene import Effects
    mod = cases.load_case("square")
    err = {}
    for method in ("grid", "mpm"):
        sc = cases.build(mod, cases.resolve_params(mod, {"cfl": cfl}), method)
        sc = dataclasses.replace(sc, effects=Effects(gas_dynamics=False))
        err[method] = run(sc, analyse=mod.analyse).summary["errors"]["L1_vf"]
    print(f"square, pure advection, cfl {cfl}: L1(vf) grid {err['grid']:.4f}, "
          f"MPM {err['mpm']:.4f}")
    return err


def test_square_small_courant_mpm_better_than_grid():
    # cfl 0.1: many small fluxes a cell. Before particle materials took their place in the
    # concentration method's classes (acceptor's materials first, front_far), light leaked into
    # the body at its trailing edges wherever the priority rule's far-side test failed: MPM
    # 0.50 against grid 0.18. Measured now 0.111 against 0.182 (0.61); asserted below 0.8
    err = square_l1(0.1)
    assert err["mpm"] < 0.8 * err["grid"]


@pytest.mark.xfail(strict=True, reason="open: at cfl 0.1 the MPM's volume-fraction error is 0.61 "
                   "of grid-only's (0.111 / 0.182), not the quarter it is at cfl 0.5 (0.020 / "
                   "0.078); the small-volume merge (min_volume 0.02) is the lever (0.036 without "
                   "it, 0.042 merging only partners within 0.3 cell widths), but the shell needs "
                   "it (median peak 7.2 without, 5.0 with the near-partner rule: its gas smears)")
def test_square_small_courant_mpm_third_of_grid():
    err = square_l1(0.1)
    assert err["mpm"] <= err["grid"] / 3  # the 2D target, at any Courant number
