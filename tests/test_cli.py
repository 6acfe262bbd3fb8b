"""The `mmpc` command: listing, runs, bad input (one line, exit status 2), restart bit for bit."""
import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import ROOT, refused_in_one_line

MMPC = [sys.executable, "-m", "mmpc.cli"]


def mmpc(*args, cwd=None):
    return subprocess.run(MMPC + list(args), capture_output=True, text=True, cwd=cwd or ROOT,
                          timeout=120)


def test_cases_lists_every_case_with_a_description():
    r = mmpc("cases")
    assert r.returncode == 0
    names = [line.split()[0] for line in r.stdout.splitlines()]
    for c in ("sod", "shock1d", "noh", "blast"):
        assert c in names
    assert all(len(line.split()) > 1 for line in r.stdout.splitlines())
    p = mmpc("cases", "--params", "sod")
    assert p.returncode == 0 and "nx = 200" in p.stdout and "direction" in p.stdout


@pytest.mark.parametrize("args,field", [
    (["run", "nosuchcase"], "case"),
    (["run", "sod", "--set", "nx=-3"], "nx"),
    (["run", "sod", "--set", "nx=abc"], "nx"),
    (["run", "sod", "--set", "nx=2.5"], "nx"),
    (["run", "sod", "--set", "cfl=1.5"], "cfl"),
    (["run", "sod", "--set", "cfl=0"], "cfl"),
    (["run", "sod", "--set", "cfl=nan"], "cfl"),
    (["run", "sod", "--set", "t_end=inf"], "t_end"),
    (["run", "sod", "--set", "direction=z"], "direction"),
    (["run", "sod", "--set", "bogus=1"], "bogus"),
    (["run", "sod", "--set", "nx"], "nx"),
    (["run", "sod", "--method", "pic"], "method"),
    (["run", "sod", "--method", "nonsense"], "method"),
    (["run", "sod", "--max-steps", "0"], "max-steps"),
    (["run", "--restart", "/nonexistent/dir"], "restart"),
    (["run", "sod", "--threads", "0"], "threads"),
    (["run", "sod", "--threads", "100000"], "threads"),
])
def test_bad_input_is_one_line_and_status_2(args, field, tmp_path):
    r = mmpc(*args, "--out", str(tmp_path / "o"), cwd=tmp_path) if args[0] == "run" and \
        "--restart" not in args else mmpc(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert field in lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()  # refused before anything ran


def test_run_writes_the_contract_files(tmp_path):
    out = tmp_path / "sod"
    r = mmpc("run", "sod", "--set", "nx=50", "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    s = json.loads((out / "summary.json").read_text())
    for key in ("case", "method", "geometry", "nx", "ny", "t_end", "t", "steps", "wall_s",
                "params", "materials", "total_energy0", "total_energy", "particles",
                "density_min", "density_max", "errors", "diagnostics", "stages"):
        assert key in s
    assert s["t"] == s["t_end"] == 0.2
    assert s["params"]["nx"] == 50
    from mmpc import read_grid, read_series
    series = read_series(out)
    assert [t for t, _ in series] == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2])
    g = read_grid(series[-1][1])
    for name in ("density", "pressure", "specific_internal_energy", "vf_gas", "density_gas",
                 "velocity"):
        assert name in g
    assert g["density"].shape == (2, 50) and g["velocity"].shape == (3, 51, 3)
    # the snapshot holds the run's final field
    assert g["density"].min() == pytest.approx(s["density_min"], rel=1e-15)


def test_restart_continues_bit_for_bit(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    args = ["--set", "nx=80", "--set", "ny=8", "--set", "geometry=axisymmetric", "--quiet"]
    assert mmpc("run", "noh", *args, "--out", str(full)).returncode == 0
    r = mmpc("run", "noh", *args, "--out", str(part), "--max-steps", "17")
    assert r.returncode == 0, r.stderr
    s = json.loads((part / "summary.json").read_text())
    assert not s["complete"] and s["steps"] == 17
    r = mmpc("run", "--restart", str(part), "--quiet")
    assert r.returncode == 0, r.stderr
    from mmpc.io import load_checkpoint
    a, ma = load_checkpoint(full / "checkpoint.npz")
    b, mb = load_checkpoint(part / "checkpoint.npz")
    assert ma["step"] == mb["step"]
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert len(ma["entries"]) == len(mb["entries"])


def test_restart_refuses_a_checkpoint_of_other_ghost_layers(tmp_path):
    # a PPM run keeps 4 ghost layers since PPM runs over MPI; a checkpoint it wrote with 2
    # (as before) cannot continue: one line naming the field and both shapes, no traceback
    out = tmp_path / "ppm"
    r = mmpc("run", "sod", "--set", "remap_order=3", "--max-steps", "3", "--out", str(out),
             "--quiet")
    assert r.returncode == 0, r.stderr
    from mmpc.io import load_checkpoint, save_checkpoint
    from mmpc.state import State
    a, meta = load_checkpoint(out / "checkpoint.npz")
    assert a["rho"].shape == (2 + 8, 200 + 8)  # sod's 200 x 2 cells, four layers a side
    for k in State.FIELDS:
        a[k] = a[k][..., 2:-2, 2:-2]  # as two layers a side would hold them
    save_checkpoint(out / "checkpoint.npz", a, meta)
    refused_in_one_line(["run", "--restart", str(out)], "ghost layers")


def test_restart_with_a_later_t_end(tmp_path):
    out = tmp_path / "s"
    assert mmpc("run", "sod", "--set", "nx=40", "--quiet", "--out", str(out)).returncode == 0
    r = mmpc("run", "--restart", str(out), "--set", "t_end=0.25", "--quiet")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["t"] == 0.25
    bad = mmpc("run", "--restart", str(out), "--set", "nx=10")
    assert bad.returncode == 2 and "nx" in bad.stderr


def test_explain_lists_stages():
    r = mmpc("run", "sod", "--explain")
    assert r.returncode == 0
    lines = r.stdout.splitlines()
    assert lines[0].startswith("# gas dynamics on")
    assert lines[1:5] == ["eos_viscosity_dt", "pdv_predict", "halo_p_q: p, q", "accelerate"]


def test_particle_run_writes_particles_and_counts(tmp_path):
    out = tmp_path / "x"
    r = mmpc("run", "cross", "--method", "mpm", "--particles", "band", "--quiet", "--out",
             str(out), "--set", "outputs=2")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["method"] == "mpm"
    assert s["particles"]["initial"] > 0 and s["particles"]["max"] >= s["particles"]["final"] > 0
    assert [m["particles"] for m in s["materials"]] == ["none", "band"]
    from mmpc.io import read_points
    p = read_points(out / "particles_0002.vtp")
    for name in ("material", "volume", "density", "specific_internal_energy", "mass", "id",
                 "lineage"):
        assert name in p
    assert len(p["x"]) == s["particles"]["final"]
    # in the band only part of the cross is on particles (the rest is grid form inside)
    assert 0 < p["mass"].sum() < s["materials"][1]["mass"]


def test_particles_refused_where_the_case_has_none():
    r = mmpc("run", "sod", "--method", "mpm")
    assert r.returncode == 2 and "no particle materials" in r.stderr


def test_a_run_that_turns_nan_stops_with_one_line_and_status_1(tmp_path, monkeypatch, capsys):
    # a fault injected after step 3 (a NaN density in one cell): the run must not go on to
    # report NaN fields as complete; it stops that step, one line on stderr, status 1
    from mmpc import cli
    from mmpc.solver import Solver
    step = Solver.step

    def faulty(self, dt):
        step(self, dt)
        if self.state.step == 3:
            self.state.rho[3, 3] = np.nan

    monkeypatch.setattr(Solver, "step", faulty)
    rc = cli.main(["run", "sod", "--set", "nx=20", "--out", str(tmp_path / "r"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert len(err) == 1 and "not finite" in err[0] and "step 3" in err[0]
    # the summary says it broke (never "complete"); the start's checkpoint is kept whole
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert not s["complete"] and "not finite" in s["failed"]
    from mmpc.io import folder
    assert float(folder.read_checkpoint(tmp_path / "r")[0]["_t"]) == 0.0
