"""The accuracy-against-time study, quick variant: pipeline end to end, and what it must show."""
import csv

import pytest


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from postproc.study import study
    out = study(tmp_path_factory.mktemp("study"), quick=True, progress=None)
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["error"], r["wall_s"], r["nx"] = float(r["error"]), float(r["wall_s"]), int(r["nx"])
    return out, rows


def curve(rows, problem, method, ppc=""):
    rs = [r for r in rows if r["problem"] == problem and r["method"] == method
          and r["ppc"] == ppc]
    return {r["nx"]: r["error"] for r in sorted(rs, key=lambda r: r["nx"])}


def test_outputs_exist_with_the_columns(quick):
    out, rows = quick
    for c in ("problem", "method", "nx", "ny", "ppc", "error", "wall_s", "steps",
              "particles_max", "peak_mem_mb", "other_errors"):
        assert c in rows[0]
    assert {r["ppc"] for r in rows if r["problem"] == "cross"} == {"", "1", "4", "9"}
    assert {r["problem"] for r in rows} == {"cross", "sod", "shock1d", "blast", "vortex@0.5",
                                            "vortex@0.25", "vortex@0.1"}
    assert (out / "error_vs_time.png").stat().st_size > 10_000
    table = (out / "table.md").read_text()
    assert "order" in table and "cheapest" in table


def test_cross_mpm_at_n_beats_grid_at_2n(quick):
    _, rows = quick
    grid = curve(rows, "cross", "grid-2nd")
    mpm = curve(rows, "cross", "mpm-all", "4")
    pairs = [(n, mpm[n], grid[2 * n]) for n in mpm if 2 * n in grid]
    print("cross: (N, MPM(N), grid(2N))", pairs)
    assert pairs and all(m < g for _, m, g in pairs)


@pytest.mark.parametrize("problem,method,ppc", [
    ("cross", "grid-2nd", ""), ("cross", "mpm-all", "1"), ("cross", "mpm-all", "4"),
    ("sod", "grid-donor", ""), ("sod", "grid-2nd", ""),
    ("sod", "lagrangian", ""),
    ("shock1d", "grid-2nd", ""), ("shock1d", "mpm-all", "4"), ("blast", "grid-2nd", ""),
    ("blast", "mpm-all", "1")])
def test_errors_fall_with_resolution(quick, problem, method, ppc):
    _, rows = quick
    e = list(curve(rows, problem, method, ppc).values())
    # the finest is well below the coarsest; each refinement does not make it worse by more
    # than 50 %, except that the blast's shock radius is a cell centre: it cannot resolve
    # better than half a cell, so below that level (0.5 dx / R) a refinement may go either way
    # (measured: MPM-all 0.0016 at 80 cells, 0.0042 at 160, half a cell 0.027 and 0.014)
    c = curve(rows, problem, method, ppc)
    floor = {n: 0.0 for n in c}
    if problem == "cross" and method == "mpm-all":
        # from 60^2 on the cross's edges are on grid lines and the translation is exact: round-off
        # (growing with the number of steps), below any fall a refinement could show
        assert all(c[n] <= 1e-12 for n in c if n >= 60)
        floor = {n: 1e-12 for n in c}
    if problem == "blast":
        from mmpc import cases
        from postproc.study import PROBLEMS
        mod = cases.load_case("blast")
        fixed = PROBLEMS["blast"][4]
        R = mod.exact(cases.build(mod, cases.resolve_params(mod, fixed))).shock_radius(
            fixed["t_end"])
        floor = {n: 0.5 * fixed["size"] / n / R for n in c}
    assert e[-1] < 0.5 * e[0]
    ns = list(c)
    assert all(c[b] < max(1.5 * c[a], floor[b]) for a, b in zip(ns, ns[1:]))


@pytest.mark.parametrize("cfl", ["0.5", "0.25", "0.1"])
def test_rotating_disc_mpm_beats_grid_at_every_courant_number(quick, cfl):
    # the disc at 16^2 and 32^2 (4 particles per cell): MPM's boxes keep the interface, the
    # grid smears it over cells -- at each resolution MPM's E well under grid-only's
    _, rows = quick
    grid = curve(rows, f"vortex@{cfl}", "grid-2nd")
    mpm = curve(rows, f"vortex@{cfl}", "mpm-all", "4")
    print(f"vortex cfl {cfl}: MPM {mpm}, grid {grid}")
    assert mpm and all(mpm[n] < 0.5 * grid[n] for n in mpm)
