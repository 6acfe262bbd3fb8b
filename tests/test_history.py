"""Lagrangian history variables on particles (docs/verification.md, "Lagrangian history on
particles"): the update rules, splitting copies, merging combines (mass-weighted or max), the
grid copy under band coverage, output, and the blast's peak pressure against the exact Sedov
post-shock pressure."""
import functools
import math

import numpy as np
import pytest

from helpers import cli, line, parts, refused_in_one_line, run_case, shared_run
from mmpc import (Boundaries, Control, Everywhere, Grid, IdealGas, Material, Particles, Region,
                  Scene)
from mmpc.checks import invariants
from mmpc.solver import Solver
from mmpc.state import G

ROUND = 1e-12  # sums of a few products: round-off only


def hist(h, name):
    P = h.part
    return P.h[P.history.index(name), :P.n]


def test_split_copies_and_merge_combines_mass_weighted_or_max():
    # the hand-made line of test_particles: a heavy box filling cell 1 (vol 1) moves 0.3, its
    # leading 0.3 crosses x = 2 as a daughter; the next 0.3 step's daughter joins the first
    # into one box (pieces of one particle) in cell 2; the mother (0.4) stays behind
    for comb in ("mass", "max"):
        h = line(heavy=(1.0, 2.0), history=(f"origin_x:{comb}",))
        hist(h, "origin_x")[0] = 1.2
        h.step(0.3)
        p = parts(h)
        # the split copied the mother's value to her daughter
        assert np.all(hist(h, "origin_x") == 1.2)
        # give the daughter another value: the merge must combine them
        d = [j for j in range(h.part.n) if h.part.lin[j] >= 0][0]
        hist(h, "origin_x")[d] = 5.0
        h.step(0.3)
        p = parts(h)
        assert len(p) == 2
        o = np.argsort(h.part.x[:h.part.n])
        left, right = hist(h, "origin_x")[o]
        assert left == 1.2  # the mother keeps hers
        # merged: the first daughter's 0.3 at 5.0 with the second's 0.3 at 1.2 (one density:
        # volume weights)
        want = (0.3 * 5.0 + 0.3 * 1.2) / 0.6 if comb == "mass" else 5.0
        assert right == pytest.approx(want, rel=ROUND)


def rest_box(history, burn=(1.0, 1.0, 1.0), e=2.5):
    """A closed box of gas at rest, P = 0.4 rho e = 1: nothing moves, the history runs."""
    return Scene(grid=Grid(0.0, 1.0, 0.0, 1.0, 4, 4), materials=[Material("gas", IdealGas(1.4))],
                 regions=[Region(Everywhere(), "gas", 1.0, e)], control=Control(t_end=1.0),
                 boundaries=Boundaries("wall", "wall", "wall", "wall"),
                 particles=Particles("mpm", ("gas",), ppc=4, history=history, burn=burn))


@pytest.mark.parametrize("k, pref, m", [(2.0, 1.0, 1.0), (0.5, 0.5, 2.0)])
def test_burn_fraction_follows_the_rate_law_exactly(k, pref, m):
    # d lambda/dt = k (1 - lambda) (P / P_ref)^m with P = 1 held: lambda = 1 - exp(-k t / P_ref^m)
    # The step integrates it exactly for P frozen over the step, so only the product of the
    # steps' exponentials differs from exp of their sum: round-off per step.
    from mmpc import run
    sc = rest_box(("burn_fraction", "peak_pressure"), burn=(k, pref, m))
    r = run(sc)
    lam = hist(r.solver, "burn_fraction")
    exact = 1.0 - math.exp(-k * (1.0 / pref) ** m * r.state.t)
    assert r.state.t == pytest.approx(1.0)
    assert np.max(np.abs(lam - exact)) <= 1e-12 * r.state.step
    assert np.max(np.abs(hist(r.solver, "peak_pressure") - 1.0)) <= 1e-12


@pytest.mark.parametrize("coverage", ["all", "band"])
def test_history_mass_integral_conserved_and_labels_follow_the_flow(coverage):
    # cross (uniform translation by U, nothing leaves): a mass-combined label is carried by
    # splitting (copies), merging (mass-weighted), the band's grid copy (advected with the
    # material's mass fluxes, stored back on removal, read on creation, fed by conflicts a, b).
    # Its mass integral over particles + grid-form cells is therefore conserved to round-off.
    totals = []

    def hook(h):
        invariants(h)
        P, s = h.part, h.state
        n = P.n
        m = P.rho[:n] * P.vol[:n]
        tot = float(np.sum(m * P.h[0, :n]))
        mat = 1
        grid_form = ((h.pband >> mat) & 1) == 0
        I = np.zeros_like(grid_form)
        I[s.geom.interior] = True
        M = s.vf[mat] * s.rho_m[mat] * s.geom.vol
        tot += float(np.sum((M * P.hg[0, mat])[grid_form & I]))
        totals.append(tot)

    r = run_case("cross", method="mpm", coverage=coverage, on_step=hook, nx=40, ny=40,
                 history="origin_x,origin_y")
    scale = abs(totals[0])
    assert max(abs(t - totals[0]) for t in totals) <= ROUND * scale
    # the label against the exact Lagrangian answer origin = x - U t: merged parcels blend
    # neighbours and daughters sit on faces, so a particle's label is off by up to about a cell
    # (all) or a few (band: the grid copy is advected by first-order upwind fluxes); the
    # mass-weighted mean error measures drift and must stay a small fraction of a cell
    P, s = r.solver.part, r.state
    n = P.n
    U = r.solver.scene.regions[0].velocity
    dx = s.geom.dxc[G]
    m = P.rho[:n] * P.vol[:n]
    err = P.h[0, :n] - (P.x[:n] - U[0] * s.t)
    limit = {"all": 1.5, "band": 4.0}[coverage]
    assert np.max(np.abs(err)) <= limit * dx
    assert abs(np.sum(m * err) / np.sum(m)) <= 0.2 * dx


def test_conservation_untouched_by_history():
    # the particle conservation test's figures with every history variable on. History never
    # enters the equations, but the merge joins pieces across lineages only where their
    # history agrees (a join would blend what they record: docs/decisions.md, "A merge that
    # changes neither shape nor state"), so the runs keep different pieces apart. Each join
    # is exact; what differs is which pieces later reach the cap. Both runs conserve, and the
    # difference between them is a small part of the method's own error against the exact
    # solution (a tenth: were history feeding the flow, the difference would be of the
    # error's size)
    all_h = "peak_pressure,peak_density,burn_fraction,peak_cell_pressure,origin_x,origin_y"
    a = shared_run("shock1d", method="mpm", nx=60)  # (checked after every step)
    b = shared_run("shock1d", method="mpm", nx=60, history=all_h)
    for r in (a, b):
        for m in r.summary["materials"]:
            assert abs(m["mass"] - (m["mass0"] - sum(m["mass_out"].values()))) \
                <= ROUND * m["mass0"]
    g = a.state.geom
    dx = np.diff(g.xn[g.interior_nodes[1]])
    diff = np.sum(np.abs(a.state.rho[g.interior].mean(axis=0)
                         - b.state.rho[g.interior].mean(axis=0)) * dx)
    print(f"shock1d with and without history: L1 difference {diff:.4f}, L1 error "
          f"{a.summary['errors']['L1_density']:.4f}")
    assert diff <= 0.1 * a.summary["errors"]["L1_density"]
    Pb = b.solver.part
    # (a peak need not bound the present value: a mass-weighted merge averages peaks by mass
    # while the merged pressure is volume-weighted, and the remap's kinetic-energy return
    # lands after the step's update)
    assert np.all(np.isfinite(b.solver.part.h[:, :Pb.n]))
    lam = hist(b.solver, "burn_fraction")
    assert np.all((lam >= 0) & (lam <= 1))


def test_no_history_no_stage():
    from mmpc import cases
    plain = cases.prepare("blast").scene
    with_h = cases.prepare("blast", {"history": "peak_pressure"}).scene
    assert "particles_history" not in Solver.stage_names(plain)
    assert "particles_history" in Solver.stage_names(with_h)
    assert with_h.particles.history == ("peak_pressure",)


@pytest.mark.parametrize("args, word", [
    (["blast", "--set", "history=peak_presure"], "history"),
    (["blast", "--set", "history=peak_pressure:min"], "combine"),
    (["blast", "--method", "grid", "--set", "history=peak_pressure"], "history"),
    (["blast", "--set", "burn_m=11"], "burn_m"),
])
def test_bad_history_is_one_line_status_2(args, word, tmp_path):
    refused_in_one_line(["run", *args, "--out", str(tmp_path / "o")], word)
    assert not (tmp_path / "o").exists()  # refused before anything ran


def test_history_in_snapshots_and_rendered(tmp_path):
    import pyvista as pv
    out = tmp_path / "b"
    code, _, err = cli("run", "blast", "--set", "nx=20", "--set", "ny=20", "--set", "size=2",
                       "--set", "t_end=10", "--set", "outputs=1", "--set",
                       "history=peak_pressure,burn_fraction", "--quiet", "--out", str(out))
    assert code == 0, err
    pts = pv.read(out / "particles_0001.vtp")
    assert pts["peak_pressure"].shape == (pts.n_points,)
    assert np.all(pts["peak_pressure"] >= 0) and pts["peak_pressure"].max() > 0
    assert "burn_fraction" in pts.point_data
    code, _, err = cli("render", str(out), "--field", "peak_pressure", "--particles")
    assert code == 0, err
    png = out / "peak_pressure.png"
    assert png.stat().st_size > 5000


def test_restart_keeps_history_bit_for_bit(tmp_path):
    from mmpc import cases, run
    sc = cases.prepare("blast", {
        "nx": 16, "ny": 16, "size": 2.0, "t_end": 5.0, "outputs": 2, "materials": 2,
        "history": "peak_pressure,origin_x"}, None, "band").scene
    full = run(sc, tmp_path / "full")
    run(sc, tmp_path / "part", max_steps=40)
    resumed = run(sc, tmp_path / "part", restart=True)
    a, b = full.solver.part, resumed.solver.part
    assert a.n == b.n
    assert np.array_equal(a.h[:, :a.n], b.h[:, :b.n])
    assert np.array_equal(a.hg, b.hg)


@functools.lru_cache(maxsize=None)  # 60 cells serve the default test and the slow one
def blast_peaks(n):
    """Seed problem 3 on a 3 x 3 box (dx = 3 / n; the shock ends at R = 2.19): the median over
    particles with initial radius in [0.3, 0.9] R of peak pressure / p_s(r0), from the
    particle's own state and from its cells along its path."""
    from mmpc import cases, run
    case = cases.prepare("blast", {
        "nx": n, "ny": n, "size": 3.0, "outputs": 1,
        "history": "peak_pressure,peak_cell_pressure,origin_x,origin_y"})
    pk = case.module.peak_pressures(run(case.scene))
    return (float(np.median(pk["peak_pressure"] / pk["p_s"])),
            float(np.median(pk["peak_cell_pressure"] / pk["p_s"])))


@pytest.mark.slow  # a convergence study: three resolutions of the blast with particles (1 min)
def test_blast_peak_pressure_follows_sedov_and_converges():
    # The scheme's own shock is smeared over ~3 cells, and the Sedov pressure falls steeply
    # behind the front (p = 0.75 p_s at xi = 0.95), so the captured peak is below p_s by an
    # amount that shrinks with dx. Measured (median ratio, particles / grid along the path):
    # 30 cells 0.41 / 0.62, 60 cells 0.56 / 0.67, 120 cells 0.70 / 0.76. The grid's own
    # Eulerian peak (max over time of a fixed cell) is 0.56 / 0.67 / 0.79: particles carry
    # the scheme's peak, they cannot beat it. Asserted: within the band the measurements set
    # (no peak above the exact one; at 60 cells at least half of it) and the error falls by at
    # least 20 % per halving of dx (measured 25 % and 32 %).
    p30, c30 = blast_peaks(30)
    p60, c60 = blast_peaks(60)
    assert 0.3 < p30 < p60 < 1.0
    assert p60 > 0.5
    assert (1 - p60) <= 0.8 * (1 - p30)
    assert 0.3 < c30 < 1.0 and 0.3 < c60 < 1.0


@pytest.mark.slow
def test_blast_peak_pressure_120():
    p60, _ = blast_peaks(60)
    p120, c120 = blast_peaks(120)
    assert p120 > 0.65 and (1 - p120) <= 0.8 * (1 - p60)


def test_each_rule_has_its_kernel_switch_and_each_switch_a_rule():
    # the rules are declared once (mmpc.history, pure Python); the kernel's switch is found by
    # the rule's name (stages/history.py), so neither list can gain a name the other lacks
    from mmpc import _plagrange
    from mmpc.history import RULES
    from mmpc.stages.history import kernel_codes
    codes, combine = kernel_codes(tuple(RULES) + ("peak_pressure:max",))
    assert list(codes[:-1]) == [int(_plagrange.History[n.upper()]) for n in RULES]
    assert {h.name.lower() for h in _plagrange.History} == set(RULES)
    assert list(combine) == [0] * len(RULES) + [1]
