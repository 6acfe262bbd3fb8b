"""Marker particles: the monotone particle method's rules on hand-made grids, exactness of 1D
advection, conservation cell by cell, and the comparison with classical PIC."""
import numpy as np
import pytest

from helpers import line, merge_kernel, no_merge, parts, run_case, shared_run
from mmpc.checks import invariants
from mmpc.state import G

ROUND = 1e-12  # volumes and masses move by sums of a few terms: round-off only


def heavy_volumes(h):
    s = h.state
    return (s.vf[1, G, G:G + s.geom.nx] * s.geom.vol[G, G:G + s.geom.nx])


def moment(h):
    P = h.part
    return float(np.sum(P.vol[:P.n] * P.x[:P.n]))


def test_dV_negative_gives_the_leading_part_pro_rata():
    # one particle of volume 1 whose box is [1.4, 2.0] (narrower than its volume: its part
    # beyond a face carries more than the geometry) moves 0.6 to [2.0, 2.6]: all of it is
    # beyond x = 2, which passes 0.6 -> the leading 0.6 of its volume ([2.24, 2.6]) goes over as
    # a daughter, the rest ([2.0, 2.24]) stays in cell 1; the pair keeps sum V x (2.3)
    h = line()
    no_merge(h)
    h.part.x[0], h.part.wx[0] = 1.7, 0.6
    h.step(0.6)
    p = parts(h)
    assert len(p) == 2
    m, d = p
    assert m["cell"] == 1 and m["vol"] == pytest.approx(0.4) and m["x"] == pytest.approx(2.12)
    assert d["cell"] == 2 and d["vol"] == pytest.approx(0.6) and d["x"] == pytest.approx(2.42)
    assert d["wx"] == pytest.approx(0.36) and m["wx"] == pytest.approx(0.24)
    assert d["lin"] == m["id"] and m["lin"] == -1
    assert moment(h) == pytest.approx(2.3, abs=ROUND)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.4, 0.6], abs=ROUND)


def test_dV_positive_takes_a_slab_and_steps_the_source_back():
    # a box [0.9, 1.5] of volume 1 moves 0.3 to [1.2, 1.8]: nothing beyond x = 2, which passes
    # 0.3 out of a cell of pure heavy -> a slab of 0.3 from the box's leading side ([1.62, 1.8])
    # goes against the face ([2.0, 2.18]); what is left ([1.2, 1.62]) steps back by as much as
    # keeps sum V x (1.5): to 1.41 - 0.3 (2.09 - 1.71) / 0.7
    h = line(heavy=(1.0, 2.0))
    no_merge(h)
    h.part.x[0], h.part.wx[0] = 1.2, 0.6
    h.step(0.3)
    p = parts(h)
    assert len(p) == 2
    m, d = p
    assert m["cell"] == 1 and m["vol"] == pytest.approx(0.7)
    assert m["x"] == pytest.approx(1.41 - 0.3 * 0.38 / 0.7) and m["wx"] == pytest.approx(0.42)
    assert d["cell"] == 2 and d["vol"] == pytest.approx(0.3) and d["x"] == pytest.approx(2.09)
    assert d["lin"] == m["id"]
    assert moment(h) == pytest.approx(1.5, abs=ROUND)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.7, 0.3], abs=ROUND)


def test_translation_cuts_boxes_exactly_and_merges_them_back():
    # a box that fills its cell moves 0.3 (volume flux 0.3): its leading 0.3 crosses, and the
    # next step's piece joins it in cell 2 into one box again (pieces of one lineage that form
    # a box merge); with merging, every box's area is its volume
    h = line(heavy=(1.0, 2.0))
    for _ in range(2):
        h.step(0.3)
    p = parts(h)
    assert [q["cell"] for q in p] == [1, 2]
    assert [q["vol"] for q in p] == pytest.approx([0.4, 0.6])
    assert [q["x"] for q in p] == pytest.approx([1.8, 2.3])
    assert [q["wx"] for q in p] == pytest.approx([0.4, 0.6])
    assert heavy_volumes(h) == pytest.approx([0.0, 0.4, 0.6], abs=ROUND)


def test_pieces_of_one_particle_merge_only_into_a_box():
    # mother (id 0) [0, 0.5] x [0, 1] and her daughter [0.5, 1] x [0, 1]: one box again, with
    # the mother's identity, the volume-weighted centre and the union's widths
    r = merge_kernel([0.25, 0.75], [0.5, 0.5], [0.5, 0.5], [1, 1], [0.5, 0.5], [-1, 0])
    assert list(r["id"]) == [0]
    assert (r["x"][0], r["y"][0], r["wx"][0], r["wy"][0]) == pytest.approx((0.5, 0.5, 1, 1))
    assert r["vol"][0] == pytest.approx(1.0) and r["e"][0] == pytest.approx(0.5)
    # the same two with a gap between them ([0, 0.4] and [0.6, 1]): not a box, they stay
    r = merge_kernel([0.2, 0.8], [0.5, 0.5], [0.4, 0.4], [1, 1], [0.4, 0.4], [-1, 0])
    assert len(r["id"]) == 2
    # pieces of different particles that happen to form a box stay apart
    r = merge_kernel([0.25, 0.75], [0.5, 0.5], [0.5, 0.5], [1, 1], [0.5, 0.5], [-1, -1])
    assert len(r["id"]) == 2


def test_one_states_boxes_become_the_fewest_slabs_of_their_union():
    # an L of three boxes of one state from three lineages ([0, 0.5] x [0, 0.5],
    # [0.5, 1] x [0, 0.5], [0, 0.5] x [0.5, 1]): two slabs, the lower band whole and the
    # upper band's run, the volume shared by area and the state kept
    x, y, w = [0.25, 0.75, 0.25], [0.25, 0.25, 0.75], [0.5, 0.5, 0.5]
    r = merge_kernel(x, y, w, w, [0.25] * 3, [-1] * 3, e=[3.0] * 3)
    boxes = sorted(zip(r["x"], r["y"], r["wx"], r["wy"], r["vol"]), key=lambda b: b[1])
    assert len(boxes) == 2
    assert boxes[0] == pytest.approx((0.5, 0.25, 1.0, 0.5, 0.5))
    assert boxes[1] == pytest.approx((0.25, 0.75, 0.5, 0.5, 0.25))
    assert np.all(r["e"] == 3.0)
    # the same boxes in two states (one energy differs): nothing joins across them
    assert len(merge_kernel(x, y, w, w, [0.25] * 3, [-1] * 3, e=[3.0, 3.0, 4.0])["id"]) == 3
    # boxes that overlap (by a tenth of the cell): not one union of slabs, they stay
    r = merge_kernel([0.25, 0.65], [0.5, 0.5], [0.5, 0.5], [1, 1], [0.5, 0.5], [-1, -1],
                     e=[3.0, 3.0])
    assert len(r["id"]) == 2
    # classical PIC (joins False): its points are never re-partitioned
    assert len(merge_kernel(x, y, w, w, [0.25] * 3, [-1] * 3, e=[3.0] * 3,
                            joins=False)["id"]) == 3


def test_small_and_surplus_particles_merge_where_they_smear_least():
    # a particle of 1e-7 of the cell merges with its neighbour in line (their union's box
    # grows least), not with the one across the cell; the volume-weighted centre is kept
    x, y = [0.1, 0.3, 0.9], [0.5, 0.5, 0.9]
    r = merge_kernel(x, y, [0.2, 0.2, 0.2], [0.2, 0.2, 0.2], [1e-7, 0.04, 0.04], [-1, -1, -1])
    assert len(r["id"]) == 2
    assert r["vol"][0] == pytest.approx(0.04 + 1e-7)
    assert r["x"][0] == pytest.approx((1e-7 * 0.1 + 0.04 * 0.3) / (0.04 + 1e-7))
    # more than nmax: the smallest merges away until nmax are left
    r = merge_kernel([0.1, 0.3, 0.5, 0.7], [0.5] * 4, [0.2] * 4, [0.2] * 4,
                     [0.01, 0.02, 0.03, 0.04], [-1] * 4, nmax=2)
    assert len(r["id"]) == 2 and r["vol"].sum() == pytest.approx(0.1)


def test_the_box_beyond_the_face_goes_before_the_grid_material_behind_it():
    # trailing edge: cell 1 holds light [1, 1.5] (grid) and heavy [1.5, 2] on one box (the
    # staircase seeding); cell 2 is pure heavy, cell 0 light. The box moves 0.3 to [1.8, 2.3]:
    # its part beyond x = 2 is the face's flux 0.3, so heavy goes, not the light behind it
    h = line(heavy=(1.5, 3.0), n=3)
    h.step(0.3)
    # heavy now [1.8, 3.3]: 0.2 left in cell 1, cell 2 full (what passed x = 3 left the grid)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.2, 1.0], abs=ROUND)


def test_a_box_wholly_beyond_goes_whole_and_the_grid_material_fills_the_rest():
    # cell 0: light [0, .5] behind heavy [.5, 1] (one box, put at 0.95: [0.7, 1.2]); cell 1 pure
    # light, inflow of light. The box moves 0.7 to [1.4, 1.9], all of it beyond x = 1: it goes
    # whole (0.5 of the face's 0.7) and light fills the rest: heavy is all in cell 1
    h = line(heavy=(0.5, 1.0), n=3)
    h.part.x[0] = 0.95
    h.step(0.7)
    assert heavy_volumes(h) == pytest.approx([0.0, 0.5, 0.0], abs=ROUND)


@pytest.mark.parametrize("ppc", [1, 2, 4])
def test_1d_advection_on_particles_is_exact(ppc):
    r = shared_run("slab", method="mpm", ppc=ppc)  # (checked after every step)
    e = r.summary["errors"]
    # the §4 rules move exactly the face's volume flux of the slab: exact field to round-off
    assert e["max_vf_error"] <= ROUND, e


def test_1d_pic_is_not_exact():
    e = shared_run("slab", method="pic", ppc=2).summary["errors"]
    assert e["max_vf_error"] > 0.05  # whole particles jump: volume per cell is lumpy


def test_conservation_cell_by_cell_and_particle_energy():
    r = shared_run("cross", method="mpm")  # (checked after every step)
    s, P = r.state, r.solver.part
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
    grid = shared_run("cross", method="grid").summary["errors"]
    mpm = shared_run("cross", method="mpm").summary["errors"]
    pic = shared_run("cross", method="pic").summary["errors"]
    ratio = mpm["L1_density"] / grid["L1_density"]
    print(f"cross L1(rho): grid {grid['L1_density']:.4f}, MPM {mpm['L1_density']:.4f} "
          f"(ratio {ratio:.2f}), PIC {pic['L1_density']:.4f}; PIC range "
          f"[{pic['density_min']:.3f}, {pic['density_max']:.3f}]")
    assert 1 - ROUND <= mpm["density_min"] and mpm["density_max"] <= 10 * (1 + ROUND)
    assert ratio < 0.5  # the boxes carry the cross exactly (ratio ~1e-13; tests/test_transport.py)
    assert pic["density_max"] > 10.1 and pic["density_min"] < 0.9  # PIC's non-monotonicity


def test_momentum_correction_guard_at_rest():
    # everything at rest: particle momentum is 0 in every cell, lambda is undefined -> 1
    h = line(u=0.0, momentum_correction=True)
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
    grid = shared_run("shock1d", method="grid").summary["errors"]
    mpm = shared_run("shock1d", method="mpm").summary  # (checked after every step)
    pic = shared_run("shock1d", method="pic").summary["errors"]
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


@pytest.fixture(scope="module")
def shell_mpm():
    """The MPM shell at 110^2, cfl 0.5, invariants checked after every step."""
    seen, counts = [], []

    def hook(h):
        invariants(h)
        seen.append(per_cell_max(h))
        counts.append((h.state.t, h.part.n))

    return run_case("shell", method="mpm", on_step=hook), seen, counts


def test_shell_mpm_particles_fall_and_stay_under_the_cap(shell_mpm):
    r, seen, counts = shell_mpm
    d, p = r.summary["diagnostics"], r.summary["particles"]
    print(f"shell MPM 110^2: max mean gas density {d['max_mean_gas_density']:.3f} at "
          f"t = {d['t_max_mean_gas_density']:.4f} (paper MPM 16.03 at 0.368); particles {p}")
    # the paper: the count "constantly decreases because both materials are compressed". Not
    # so with boxes: the first step cuts the 1-per-cell lattice of the moving shell at every
    # face it crosses (9052 -> 17454), and the pieces of one box in different cells cannot
    # merge, so the count rises while the shell's pieces spread over cells (21766 at t ~ 0.2);
    # from there the compression gathers both materials into fewer cells and the cap merges
    # them (19013 at the peak, -13 %). Asserted: the count falls from its maximum to the peak by
    # more than the merging's noise (5 %), and never more than the cap in a cell.
    t_peak = d["t_max_mean_gas_density"]
    ts, ns = np.array(counts).T
    at_peak = ns[np.searchsorted(ts, t_peak)]
    assert at_peak < 0.95 * max(ns), (at_peak, max(ns))
    assert max(seen) <= 4  # the scene's cap: never more than 4 of a material in a cell
    for m in r.summary["materials"][:2]:
        assert abs(m["mass"] / m["mass0"] - 1) <= ROUND


def shell_peaks(cfl, mpm=None):
    mpm = mpm or shared_run("shell", method="mpm", cfl=cfl).summary["diagnostics"]
    grid = shared_run("shell", method="grid", cfl=cfl).summary["diagnostics"]
    ratio = mpm["max_mean_gas_density"] / grid["max_mean_gas_density"]
    print(f"shell 110^2 cfl {cfl}: MPM {mpm['max_mean_gas_density']:.3f} at "
          f"{mpm['t_max_mean_gas_density']:.4f}, grid {grid['max_mean_gas_density']:.3f} at "
          f"{grid['t_max_mean_gas_density']:.4f}, MPM / grid {ratio:.4f}")
    return mpm, grid, ratio


def check_shell(cfl, mpm=None):
    # The MPM's peak of the mean gas density at least 0.95 of grid-only's (the paper: 16.03 /
    # 16.49 = 0.972) and at the same time within 0.01 (the paper: 0.368 and 0.369; the bound
    # of docs/verification.md, "Particle transport in 2D"). Both share the gas-dynamic stage; MPM carries the gas and the shell on particles,
    # so only the remap differs -- a peak more than 5 % above grid-only's would be as wrong as
    # one below. (The absolute peak at 110^2, 12.7, is below the paper's 16.49 since the shell's
    # painting no longer puts void between the gas and the shell: docs/decisions.md.)
    mpm, grid, ratio = shell_peaks(cfl, mpm)
    assert 0.95 <= ratio <= 1.05
    assert abs(mpm["t_max_mean_gas_density"] - grid["t_max_mean_gas_density"]) <= 0.01


def test_shell_mpm_peak_against_grid(shell_mpm):
    check_shell(0.5, shell_mpm[0].summary["diagnostics"])


@pytest.mark.slow
@pytest.mark.parametrize("cfl", [0.45, 0.55])
def test_shell_mpm_peak_against_grid_other_steps(cfl):
    check_shell(cfl)


def test_blast_mpm_radius_and_symmetry():
    grid = shared_run("blast", method="grid", nx=100, ny=100, size=10.0).summary["errors"]
    r = shared_run("blast", method="mpm", nx=100, ny=100, size=10.0)  # (checked every step)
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
    err = {}
    for method in ("grid", "mpm"):
        case = cases.prepare("square", {"cfl": cfl}, method)
        sc = dataclasses.replace(case.scene, effects=Effects(gas_dynamics=False))
        err[method] = run(sc, analyse=case.analyse()).summary["errors"]["L1_vf"]
    print(f"square, pure advection, cfl {cfl}: L1(vf) grid {err['grid']:.4f}, "
          f"MPM {err['mpm']:.4f}")
    return err


@pytest.mark.parametrize("cfl", [0.5, 0.1])
def test_square_mpm_third_of_grid_at_any_courant_number(cfl):
    # the particles carry the square exactly (boxes cut at the faces, every flux shared in
    # proportion) -- at most a third of grid-only's error at any Courant number (measured
    # ~1e-14 against 0.08 / 0.18)
    err = square_l1(cfl)
    assert err["mpm"] <= err["grid"] / 3
