"""The accuracy-against-time study (postproc/study.py): the pipeline end to end, and what the
quick variant's curves must show.

The default suite runs the pipeline (runs, CSV, plot, table) on one problem, and takes each
curve an assertion reads from the study's own run function (postproc.study.one) at the quick
resolutions, once per session. The whole quick study (every problem, method and particle
count, the curves no assertion reads among them) is `-m slow`."""
import csv

import pytest

from postproc import study as S

_ROWS = {}  # (problem, method label, nx, ppc as in runs.csv) -> the study's row


def read_rows(out):
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["error"], r["wall_s"], r["nx"] = float(r["error"]), float(r["wall_s"]), int(r["nx"])
        r["peak_mem_mb"] = float(r["peak_mem_mb"])
    return rows


def quick_curve(problem, method, ppc=""):
    """nx -> error of one of the quick study's curves (its resolutions, its fixed parameters)."""
    _, _, _, res, fixed, _ = S.PROBLEMS[problem]
    out = {}
    for n in res[0]:
        key = (problem, method, n, str(ppc))
        if key not in _ROWS:  # in this process: the curves need the errors, not the memory
            _ROWS[key] = S.one(problem, method, n, int(ppc) if ppc else None, fixed)
        out[n] = _ROWS[key]["error"]
    return out


def rows_curve(rows):
    def curve(problem, method, ppc=""):
        rs = [r for r in rows if r["problem"] == problem and r["method"] == method
              and r["ppc"] == ppc]
        return {r["nx"]: r["error"] for r in sorted(rs, key=lambda r: r["nx"])}
    return curve


def check_outputs(out, rows, problems):
    for c in ("problem", "method", "nx", "ny", "ppc", "error", "wall_s", "steps",
              "particles_max", "peak_mem_mb", "other_errors"):
        assert c in rows[0]
    assert {r["problem"] for r in rows} == set(problems)
    for p in problems:  # every declared method, particle count and quick resolution ran
        _, _, methods, res, _, ppcs = S.PROBLEMS[p]
        want = {(m, str(q) if q and S.METHODS[m][0] != "grid" else "", n) for m in methods
                for q in (ppcs if S.METHODS[m][0] != "grid" else [None]) for n in res[0]}
        assert {(r["method"], r["ppc"], r["nx"]) for r in rows if r["problem"] == p} == want
    # each run in its own process: its memory is what it took beyond the fork (0 for a run
    # small enough to fit in what the interpreter already holds), its time positive
    assert all(r["peak_mem_mb"] >= 0 and r["wall_s"] > 0 for r in rows)
    assert (out / "error_vs_time.png").stat().st_size > 10_000
    table = (out / "table.md").read_text()
    assert "order" in table and "cheapest" in table


@pytest.fixture(scope="module")
def quick_sod(tmp_path_factory):
    out = S.study(tmp_path_factory.mktemp("study"), quick=True, problems=["sod"], progress=None)
    rows = read_rows(out)
    for r in rows:  # the same runs as quick_curve's (one() with the same arguments)
        _ROWS.setdefault((r["problem"], r["method"], r["nx"], r["ppc"]), r)
    return out, rows


def test_pipeline_writes_runs_plot_and_table(quick_sod):
    check_outputs(*quick_sod, ["sod"])


def test_the_study_declares_every_problem_and_particle_count():
    # what the whole study runs (the pipeline above runs every declared method and resolution)
    assert set(S.PROBLEMS) == {"cross", "sod", "shock1d", "blast", "vortex@0.5", "vortex@0.25",
                               "vortex@0.1"}
    _, _, methods, _, _, ppcs = S.PROBLEMS["cross"]
    assert sorted(ppcs) == [1, 4, 9] and "grid-2nd" in methods and "mpm-all" in methods


def check_cross_mpm_at_n_beats_grid_at_2n(curve):
    grid = curve("cross", "grid-2nd")
    mpm = curve("cross", "mpm-all", "4")
    pairs = [(n, mpm[n], grid[2 * n]) for n in mpm if 2 * n in grid]
    print("cross: (N, MPM(N), grid(2N))", pairs)
    assert pairs and all(m < g for _, m, g in pairs)


def test_cross_mpm_at_n_beats_grid_at_2n():
    check_cross_mpm_at_n_beats_grid_at_2n(quick_curve)


FALLING = [
    ("cross", "grid-2nd", ""), ("cross", "mpm-all", "1"), ("cross", "mpm-all", "4"),
    ("sod", "grid-donor", ""), ("sod", "grid-2nd", ""),
    ("sod", "lagrangian", ""),
    ("shock1d", "grid-2nd", ""), ("blast", "grid-2nd", ""),
    # (slow: the two longest particle studies; the cross's MPM curves stay in the default run)
    pytest.param("shock1d", "mpm-all", "4", marks=pytest.mark.slow),
    pytest.param("blast", "mpm-all", "1", marks=pytest.mark.slow)]


def check_errors_fall(curve, problem, method, ppc):
    # the finest is well below the coarsest; each refinement does not make it worse by more
    # than 50 %, except that the blast's shock radius is a cell centre: it cannot resolve
    # better than half a cell, so below that level (0.5 dx / R) a refinement may go either way
    # (measured: MPM-all 0.0016 at 80 cells, 0.0042 at 160, half a cell 0.027 and 0.014)
    c = curve(problem, method, ppc)
    e = list(c.values())
    floor = {n: 0.0 for n in c}
    if problem == "cross" and method == "mpm-all":
        # the translation is exact at every resolution, the cross's edges on grid lines or
        # not (tests/test_transport.py): round-off, below any fall a refinement could show;
        # the bound is the off-face one there
        assert all(v <= 1e-10 for v in e), c
        return
    if problem == "blast":
        from mmpc import cases
        fixed = S.PROBLEMS["blast"][4]
        case = cases.prepare("blast", fixed)
        R = case.module.exact(case.scene).shock_radius(fixed["t_end"])
        floor = {n: 0.5 * fixed["size"] / n / R for n in c}
    assert e[-1] < 0.5 * e[0]
    ns = list(c)
    assert all(c[b] < max(1.5 * c[a], floor[b]) for a, b in zip(ns, ns[1:]))


@pytest.mark.parametrize("problem,method,ppc", FALLING)
def test_errors_fall_with_resolution(problem, method, ppc):
    check_errors_fall(quick_curve, problem, method, ppc)


def check_rotating_disc(curve, cfl):
    # the disc at 16^2 and 32^2 (4 particles per cell): MPM's boxes keep the interface, the
    # grid smears it over cells -- at each resolution MPM's E well under grid-only's
    grid = curve(f"vortex@{cfl}", "grid-2nd")
    mpm = curve(f"vortex@{cfl}", "mpm-all", "4")
    print(f"vortex cfl {cfl}: MPM {mpm}, grid {grid}")
    assert mpm and all(mpm[n] < 0.5 * grid[n] for n in mpm)


@pytest.mark.parametrize("cfl", [
    # at 0.5 and 0.1 the same property is in the default suite at 50^2 with a stronger bound
    # (tests/test_transport.py, test_rotation_without_lag: MPM's E at most grid-only's / 2.5)
    pytest.param("0.5", marks=pytest.mark.slow), "0.25",
    pytest.param("0.1", marks=pytest.mark.slow)])
def test_rotating_disc_mpm_beats_grid_at_every_courant_number(cfl):
    check_rotating_disc(quick_curve, cfl)


@pytest.mark.slow
def test_whole_quick_study(tmp_path):
    # every problem, method and particle count of `mmpc study --quick`, and what its curves
    # must show, from its own runs.csv
    out = S.study(tmp_path / "study", quick=True, progress=None)
    rows = read_rows(out)
    check_outputs(out, rows, list(S.PROBLEMS))
    curve = rows_curve(rows)
    check_cross_mpm_at_n_beats_grid_at_2n(curve)
    for problem, method, ppc in (getattr(f, "values", f) for f in FALLING):
        check_errors_fall(curve, problem, method, ppc)
    for cfl in ("0.5", "0.25", "0.1"):
        check_rotating_disc(curve, cfl)


def _allocate(mb):
    import numpy as np
    a = np.ones(mb * 2 ** 20 // 8)
    return float(a[-1])


MEASURE = """
import sys
sys.path[:0] = [{root!r}, {tests!r}]
from postproc import study
from test_study import _allocate
print(study.in_process(_allocate, 50)[1])
"""


def test_each_run_is_measured_in_its_own_process():
    # the memory a run takes shows (50 MB of ones: at least 45 MB above the fork, the page
    # rounding and what the allocator already held aside), and a run that fails names itself.
    # Measured from a fresh interpreter, as the study measures from its own process: forked
    # from this test process late in a full suite it read 1.3 MB, three times in a row in one
    # run (docs/defects.md; never in a fresh process)
    import subprocess
    import sys
    from pathlib import Path
    here = Path(__file__).resolve().parent
    p = subprocess.run([sys.executable, "-c", MEASURE.format(root=str(here.parent),
                                                             tests=str(here))],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    peak = float(p.stdout.split()[-1])
    assert 45 <= peak < 60, peak
    with pytest.raises(RuntimeError, match="_allocate"):
        S.in_process(_allocate, -1)


def _row(problem, method, nx, error, wall, ppc=""):
    return {"problem": problem, "method": method, "nx": nx, "ny": nx, "ppc": ppc,
            "error": error, "wall_s": wall, "steps": 1, "particles_max": 0, "peak_mem_mb": 0.0,
            "error_name": S.PROBLEMS[problem][0], "other_errors": ""}


def test_round_off_is_a_floor_not_an_order(tmp_path):
    # a curve at round-off (MPM's translation, 1e-14 to 1e-15 as it is refined) has no order
    # ("order 15" said nothing) and does not put its slower runs on the Pareto front; a curve
    # that converges keeps its fitted order (errors 1/n: order 1)
    rows = [_row("cross", "mpm-all", n, e, w, "4") for n, e, w in
            [(35, 8e-15, 0.2), (70, 1e-15, 0.8), (140, 2e-16, 3.0)]]
    rows += [_row("cross", "grid-2nd", n, 1.0 / n, w) for n, w in
             [(35, 0.1), (70, 0.4), (140, 1.6)]]
    front = S.pareto(rows)
    assert [(r["method"], r["nx"]) for r in front] == [("grid-2nd", 35), ("mpm-all", 35)]
    assert S.front_labels(rows) == ["grid-2nd", "mpm-all ppc=4"]
    assert abs(S.order_of([r for r in rows if r["method"] == "grid-2nd"]) - 1.0) < 1e-9
    reaching = [_row("cross", "pic", n, e, 1.0, "1") for n, e in [(35, 2e-3), (70, 1e-3),
                                                                   (140, 1e-15)]]
    assert abs(S.order_of(reaching) - 1.0) < 1e-9  # fitted above the floor alone
    S.table(rows, tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "| cross (L1_density = 0.05) | mpm-all ppc=4 | round-off |" in table
    assert "| cross (L1_density = 0.05) | grid-2nd | 1.00 |" in table
    assert "Pareto front: grid-2nd, mpm-all ppc=4" in table
    assert "6 runs, 0 minutes of runs in all" in table  # 6.3 s of wall times
    S.plot(rows, tmp_path)  # the floored points drawn on a log axis (no zero, no error)
    assert (tmp_path / "error_vs_time.png").stat().st_size > 10_000
