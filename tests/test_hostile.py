"""Hostile input and shared folders: one line on stderr, exit status 2, nothing allocated or
written; case scripts and their restarts; a failing analyse keeps the summary."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from helpers import ROOT

MMPC = [sys.executable, "-m", "mmpc.cli"]
SMALL = ["--quiet", "--set", "nx=12", "--set", "ny=12", "--set", "outputs=1"]


def mmpc(*args):
    """The command in this process (as `mmpc ARGS` would run; an escaping exception, i.e. a
    traceback, fails the test)."""
    import contextlib
    import io
    from mmpc import cli
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main([str(a) for a in args])
        except SystemExit as e:  # argparse's own refusals
            rc = e.code
    return subprocess.CompletedProcess(args, rc, out.getvalue(), err.getvalue())


def refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def test_a_run_larger_than_memory_is_refused_before_allocating(tmp_path):
    out = tmp_path / "big"
    line = refused(mmpc("run", "cross", "--out", out, "--set", "nx=200000", "--set",
                        "ny=200000"), "memory", "GiB")
    assert "available" in line
    assert not out.exists()


def test_outputs_that_would_fill_the_disk_are_refused(tmp_path):
    out = tmp_path / "many"
    refused(mmpc("run", "sod", "--out", out, "--set", "nx=2000000", "--set",
                 "outputs=100000000"), "disk", "outputs")
    assert not out.exists()


@pytest.mark.parametrize("kind", ["file", "under_file", "empty"])
def test_bad_out_folders_are_one_line(tmp_path, kind):
    f = tmp_path / "afile"
    f.write_text("x")
    out = {"file": f, "under_file": f / "sub", "empty": ""}[kind]
    refused(mmpc("run", "sod", "--out", out, *SMALL), "--out")
    assert f.read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_out_is_one_line(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        refused(mmpc("run", "sod", "--out", ro / "x", *SMALL), "--out")
    finally:
        ro.chmod(0o755)


def test_render_and_export_of_missing_folders_are_one_line(tmp_path):
    refused(mmpc("render", tmp_path / "nothing"), "no such run folder")
    refused(mmpc("export", tmp_path / "nothing"), "no such run folder")
    run = tmp_path / "run"
    assert mmpc("run", "sod", "--out", run, *SMALL).returncode == 0
    refused(mmpc("render", run, "--out", tmp_path / "missing" / "d.png"), "no such folder")
    refused(mmpc("render", run, "--field", "bogus"), "--field", "density")


@pytest.mark.parametrize("damage", ["truncated", "corrupted", "empty"])
def test_a_damaged_checkpoint_is_one_line(tmp_path, damage):
    run = tmp_path / "run"
    assert mmpc("run", "sod", "--out", run, *SMALL, "--max-steps", "3").returncode == 0
    ck = run / "checkpoint.npz"
    data = ck.read_bytes()
    if damage == "truncated":
        ck.write_bytes(data[: len(data) // 2])
    elif damage == "corrupted":
        mid = len(data) // 2
        ck.write_bytes(data[:mid] + bytes(b ^ 0xFF for b in data[mid:mid + 64]) + data[mid + 64:])
    else:
        ck.write_bytes(b"")
    refused(mmpc("run", "--restart", run), "checkpoint.npz is damaged",
            "rerun without --restart")


def test_a_second_run_into_a_locked_folder_is_refused_naming_the_pid(tmp_path):
    from mmpc.io import folder
    out = tmp_path / "shared"
    out.mkdir()
    with folder.lock(out):  # this process plays the first run
        line = refused(mmpc("run", "sod", "--out", out, *SMALL), "another run")
        assert str(os.getpid()) in line
    assert not (out / "run.pvd").exists()
    assert mmpc("run", "sod", "--out", out, *SMALL).returncode == 0  # free again


def test_a_busy_folder_names_the_run_also_after_it_has_written(tmp_path):
    """Once the first run has written its snapshots and checkpoint, a second run (new, with
    --overwrite, or a restart) is still told which run is writing, not to --overwrite it."""
    from mmpc.io import folder
    out = tmp_path / "shared"
    assert mmpc("run", "sod", "--out", out, *SMALL, "--max-steps", "2").returncode == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    with folder.lock(out):  # this process plays the first run, its files written
        for extra in ([], ["--overwrite"]):
            line = refused(mmpc("run", "sod", "--out", out, *SMALL, *extra), "another run")
            assert f"pid {os.getpid()}" in line
        assert f"pid {os.getpid()}" in refused(mmpc("run", "--restart", out), "another run")
        assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()
                if p.name != folder.LOCK} == {k: v for k, v in before.items()
                                              if k != folder.LOCK}


def test_a_folder_with_another_runs_files_needs_overwrite(tmp_path):
    out = tmp_path / "r"
    assert mmpc("run", "sod", "--out", out, "--quiet", "--set", "nx=12").returncode == 0
    before = sorted(p.name for p in out.glob("grid_*"))
    assert len(before) == 5
    refused(mmpc("run", "sod", "--out", out, *SMALL), "--overwrite", "another run's files")
    assert sorted(p.name for p in out.glob("grid_*")) == before  # untouched
    assert mmpc("run", "sod", "--out", out, *SMALL, "--overwrite").returncode == 0
    # the old run's later snapshots are gone: the series is the new run's alone
    assert sorted(p.name for p in out.glob("grid_*")) == ["grid_0000.vtr", "grid_0001.vtr"]
    # and a new run killed before its first snapshot cannot leave the old checkpoint behind
    assert mmpc("run", "sod", "--out", out, *SMALL, "--overwrite",
                "--max-steps", "1").returncode == 0
    _, meta = __import__("mmpc.io", fromlist=["x"]).load_checkpoint(out / "checkpoint.npz")
    assert meta["step"] == 1


def test_restart_refuses_what_it_cannot_honour(tmp_path):
    run = tmp_path / "run"
    assert mmpc("run", "sod", "--out", run, "--quiet", "--set", "nx=12",
                "--max-steps", "3").returncode == 0
    for extra, word in ((["sod"], "CASE"), (["--method", "grid"], "--method"),
                        (["--particles", "band"], "--particles"),
                        (["--out", tmp_path / "else"], "--out"),
                        (["--set", "t_end=1e-9"], "t_end")):
        refused(mmpc("run", "--restart", run, *extra), word)
    assert not (tmp_path / "else").exists()


SCRIPT = '''
"""A disc of dye in a uniform flow (a user's script)."""
import mmpc
from mmpc import Param

PARAMS = {"nx": Param(12, "cells", lo=4), "t_end": Param(0.5, "end", lo=0.0, lo_open=True),
          "rho": Param(RHO, "disc density", lo=0.0, lo_open=True)}


def rotation(x, y):
    return -(y - 0.5), x - 0.5


def scene(p):
    return mmpc.Scene(
        name="dye", grid=mmpc.Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.nx),
        materials=[mmpc.Material("water", mmpc.IdealGas(1.4)),
                   mmpc.Material("dye", mmpc.IdealGas(1.4))],
        regions=[mmpc.Region(mmpc.Everywhere(), "water", 1.0, 0.0, velocity=rotation),
                 mmpc.Region(mmpc.Circle(0.5, 0.7, 0.15), "dye", p.rho, 0.0, velocity=rotation)],
        control=mmpc.Control(t_end=p.t_end, cfl=0.5, outputs=2),
        boundaries=mmpc.Boundaries("wall", "wall", "wall", "wall"),
        effects=mmpc.Effects(gas_dynamics=False),
        particles=mmpc.Particles(method="mpm", materials=("dye",), ppc=4))
'''


def write_script(path, rho=2.0, body=SCRIPT):
    path.write_text(textwrap.dedent(body).replace("RHO", repr(rho)))
    return path


def test_a_script_without_method_runs_its_scenes_particles(tmp_path):
    script = write_script(tmp_path / "dye.py")
    r = mmpc("run", script, "--out", tmp_path / "o", "--quiet")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["method"] == "mpm" and s["particles"]["initial"] > 0
    assert s["case"] == "dye"


def test_bad_scripts_are_one_line_and_never_run(tmp_path):
    marker = tmp_path / "ran"
    no_params = tmp_path / "noparams.py"
    no_params.write_text(f"open({str(marker)!r}, 'w').write('x')\ndef scene(): pass\n")
    refused(mmpc("run", no_params, "--out", tmp_path / "o"), "PARAMS")
    assert not marker.exists()  # refused before any of it ran
    for i, args in enumerate(("", "nx", "p, q")):  # neither scene(p) nor one per parameter
        mismatch = write_script(tmp_path / f"mismatch{i}.py",
                                body=SCRIPT.replace("def scene(p)", f"def scene({args})"))
        refused(mmpc("run", mismatch, "--out", tmp_path / "o"), "scene()", "PARAMS")
    unknown = write_script(tmp_path / "unknown.py", body=SCRIPT.replace("p.rho,", "p.density,"))
    refused(mmpc("run", unknown, "--out", tmp_path / "o"), "'density'", "nx, t_end, rho")
    refused(mmpc("run", tmp_path / "missing.py"), "no such file")
    broken = tmp_path / "broken.py"
    broken.write_text("PARAMS = {}\ndef scene(:\n")
    refused(mmpc("run", broken), "syntax error", "line 2")
    assert not (tmp_path / "o").exists()


def test_scene_reads_one_read_only_object_of_the_cases_own_parameters():
    from mmpc.params import Params
    p = Params("dye", {"nx": 12, "rho": 2.0})
    assert (p.nx, p.rho) == (12, 2.0) and repr(p) == "Params(dye: nx=12, rho=2.0)"
    with pytest.raises(AttributeError, match="read-only"):
        p.nx = 24
    with pytest.raises(AttributeError, match="case 'dye' has no parameter 'ny', allowed one of "
                                             "nx, rho"):
        p.ny
    assert getattr(p, "ny", None) is None and p.nx == 12
    import pickle
    assert pickle.loads(pickle.dumps(p)) == p  # (multiprocessing sends it so)


def test_a_keyword_style_script_builds_the_same_scene(tmp_path):
    # the older form, scene(nx, t_end, rho), is still accepted (docs/decisions.md)
    import re
    from mmpc import cases
    from mmpc.state import State
    new = write_script(tmp_path / "dye_p.py")
    old = write_script(tmp_path / "dye_kw.py", body=re.sub(
        r"\bp\.", "", SCRIPT.replace("def scene(p)", "def scene(nx, t_end, rho)")))
    a, b = (cases.prepare(s, {"nx": "8", "rho": 3.0, "history": "peak_pressure"}).scene
            for s in (new, old))
    assert a.grid == b.grid and a.control == b.control and a.particles == b.particles
    assert a.params == b.params == {"nx": 8, "t_end": 0.5, "rho": 3.0,
                                    "history": "peak_pressure"}
    sa, sb = State(a).arrays(), State(b).arrays()
    for k in sa:
        assert np.array_equal(sa[k], sb[k]), k


def test_a_script_case_restarts_as_itself_and_refuses_a_changed_script(tmp_path):
    # a user's script named like a built-in case restarts as the script, not the built-in
    script = write_script(tmp_path / "cross.py", rho=3.0)
    full, part = tmp_path / "full", tmp_path / "part"
    assert mmpc("run", script, "--out", full, "--quiet").returncode == 0
    assert mmpc("run", script, "--out", part, "--quiet", "--max-steps", "4").returncode == 0
    r = mmpc("run", "--restart", part, "--quiet")
    assert r.returncode == 0, r.stderr
    from mmpc.io import load_checkpoint
    a, _ = load_checkpoint(full / "checkpoint.npz")
    b, _ = load_checkpoint(part / "checkpoint.npz")
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert json.loads((part / "summary.json").read_text())["density_max"] == pytest.approx(
        3.0, rel=0.2)  # the script's disc, not the built-in cross (density 10)
    assert mmpc("run", script, "--out", part, "--quiet", "--max-steps", "2",
                "--overwrite").returncode == 0
    write_script(script, rho=4.0)
    refused(mmpc("run", "--restart", part), "changed")


def test_a_full_disk_mid_run_is_one_line_and_the_restart_finishes(tmp_path, monkeypatch):
    import errno
    import mmpc.io as vtk  # the runner writes through mmpc.io
    from mmpc.io import load_checkpoint
    full, cut = tmp_path / "full", tmp_path / "cut"
    args = ["--quiet", "--set", "nx=24", "--set", "outputs=4"]
    assert mmpc("run", "sod", "--out", full, *args).returncode == 0
    real = vtk.write_grid
    calls = {"n": 0}

    def fills_up(path, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:  # the disk fills while the second output is written
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(vtk, "write_grid", fills_up)
    r = mmpc("run", "sod", "--out", cut, *args)
    line = r.stderr.strip()
    assert r.returncode == 1 and len(line.splitlines()) == 1 and "Traceback" not in line
    assert "disk full" in line and "--restart" in line and "t = 0.05" in line
    monkeypatch.setattr(vtk, "write_grid", real)
    assert mmpc("run", "--restart", cut, "--quiet").returncode == 0
    a, _ = load_checkpoint(full / "checkpoint.npz")
    b, _ = load_checkpoint(cut / "checkpoint.npz")
    for k in a:  # the restart continues bit for bit
        assert np.array_equal(a[k], b[k]), k


def test_check_runs_the_particle_invariants_and_the_summary_says_what_ran(tmp_path,
                                                                         monkeypatch):
    from mmpc import __version__
    from mmpc.solver import Solver
    out = tmp_path / "ok"
    assert mmpc("run", "cross", "--out", out, "--check", *SMALL).returncode == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["mmpc_version"] == __version__ and s["command"][0] == "mmpc"
    step = Solver.step

    def leak(self, dt):  # one particle loses volume: V_xi = sum V_p breaks in its cell
        step(self, dt)
        if self.state.step == 2:
            self.part.vol[0] *= 0.5

    monkeypatch.setattr(Solver, "step", leak)
    r = mmpc("run", "cross", "--out", tmp_path / "bad", "--check", *SMALL)
    assert r.returncode == 1 and "sum of particle volumes" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


BAD_SCENE = '''
"""A scene that cannot be run (tests/test_hostile.py)."""
import math
import mmpc
from mmpc import Param

PARAMS = {"nx": Param(8, "cells", lo=1)}


def scene(p):
    return mmpc.Scene(
        name="bad", grid=mmpc.Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.nx),
        materials=[mmpc.Material("gas", mmpc.IdealGas(1.4)),
                   mmpc.Material("dye", mmpc.IdealGas(1.4))],
        regions=[REGIONS], control=mmpc.Control(t_end=0.1, outputs=1), EXTRA)
'''


def refused_scene(tmp_path, regions, *words, extra="", name="bad.py", body=BAD_SCENE):
    """The scene with these regions, run from a script (BAD_SCENE or body, its form): one line
    naming words, status 2, nothing written."""
    script = tmp_path / name
    script.write_text(textwrap.dedent(body).replace("REGIONS", regions).replace(
        ", EXTRA", extra))
    out = tmp_path / "o"
    line = refused(mmpc("run", script, "--out", out, "--quiet"), *words)
    assert not out.exists()
    return line


def test_an_ideal_gas_with_negative_energy_is_refused(tmp_path):
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, -2.5)',
                  "region gas", "e: got -2.5", "[0.0, inf)")
    inflow = (',\n        boundaries=mmpc.Boundaries(left=mmpc.Boundary("inflow", "gas", 1.0, '
              '-1.0), right="outflow")')
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 2.5)',
                  "boundary left", "e: got -1.0", "[0.0, inf)", extra=inflow)


def test_regions_that_leave_cells_uncovered_are_refused(tmp_path):
    line = refused_scene(tmp_path, 'mmpc.Region(mmpc.Rect(0.0, 0.5, 0.0, 1.0), "gas", 1.0, 1.0)',
                         "32 of 64 cells", "covered by no region", "cell (4, 0)")
    assert "Everywhere()" in line
    # a disc and a half-plane that leave a corner: sampled as painting samples them
    refused_scene(tmp_path, 'mmpc.Region(mmpc.HalfPlane(1.0, 1.0, 1.0), "gas", 1.0, 1.0), '
                  'mmpc.Region(mmpc.Circle(1.0, 1.0, 0.3), "dye", 1.0, 1.0)', "of 64 cells",
                  "covered by no region")


def test_a_region_that_covers_no_cell_is_refused(tmp_path):
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0), '
                  'mmpc.Region(mmpc.Circle(3.0, 0.5, 0.2), "dye", 2.0, 1.0)',
                  "region 2 (dye", "Circle", "covers no cell", "[0.0, 1.0] x [0.0, 1.0]")


def test_regions_that_cover_the_grid_between_them_are_accepted():
    # no Everywhere(): two rectangles and a disc reaching just into a cell (one sample point)
    from mmpc import Circle, Control, Grid, IdealGas, Material, Rect, Region, Scene
    from mmpc.state import State
    sc = Scene(grid=Grid(0.0, 1.0, 0.0, 1.0, 4, 4), materials=[Material("gas", IdealGas(1.4))],
               regions=[Region(Rect(0.0, 0.5, 0.0, 1.0), "gas", 1.0, 1.0),
                        Region(Rect(0.5, 1.0, 0.0, 1.0), "gas", 2.0, 1.0),
                        Region(Circle(1.1, 0.5, 0.11), "gas", 3.0, 1.0)],
               control=Control(t_end=0.1))
    assert State(sc).mass() > 0


@pytest.mark.parametrize("body,words", [
    ("return 1.0, 1j * x", ["uy is complex"]),
    ("return np.array([x, x])[:, :3]", ["ux has shape", "the nodes' shape"]),
    ("return x", ["expected a pair (ux, uy)", "ndarray of shape"]),
    ("return None", ["expected a pair (ux, uy)", "NoneType"]),
    ("return 'ab'", ["expected a pair (ux, uy)", "str"]),
    ("return 'a', 0.0", ["ux: expected numbers", "str"]),
    ("return None, 0.0", ["ux: expected numbers", "NoneType"]),
    ("return 0.0 * x, x / 0.0", ["uy is not finite"]),
    ("return 1.0 / 0.0, 0.0", ["raised ZeroDivisionError"]),
    ("return 0.0, float('nan')", ["uy is not finite"]),
])
def test_a_bad_velocity_function_is_refused_before_anything_is_written(tmp_path, body, words):
    fn = "def swirl(x, y):\n    import numpy as np\n    " + body + "\n\n\n"
    script = BAD_SCENE.replace("def scene(p):", fn + "def scene(p):")
    line = refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0, '
                         'velocity=swirl)', "region 1 (gas): velocity swirl(x, y) of",
                         "bad.py", *words, body=script)
    assert " at t = " not in line


def test_a_time_dependent_velocity_is_tried_over_the_run_before_it_starts(tmp_path):
    # fine at t = 0, broken from t = 0.05 on (t_end = 0.1): refused before anything is written
    fn = ("def pulse(x, y, t):\n    if t > 0.04:\n        raise ValueError('too late')\n"
          "    return 0.0 * x, 0.0 * y\n\n\n")
    script = BAD_SCENE.replace("def scene(p):", fn + "def scene(p):")
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0, velocity=pulse)',
                  "velocity pulse(x, y, t)", "at t = 0.05", "raised ValueError: too late",
                  body=script)


def test_a_complex_velocity_pair_is_refused():
    from mmpc import Everywhere, Region, SceneError
    with pytest.raises(SceneError, match=r"velocity\[0\]: expected a real number, got 1j"):
        Region(Everywhere(), "gas", 1.0, 1.0, velocity=(1j, 0.0))


@pytest.mark.parametrize("param,words", [
    ('Param(2, "cells", lo=4)', ["parameter nx: got 2, allowed [4, inf)"]),
    ('Param(8.0, "size", lo=0.0, hi=1.0)', ["parameter nx: got 8.0, allowed [0.0, 1.0]"]),
    ('Param(0.0, "size", lo=0.0, lo_open=True)', ["parameter nx: got 0.0, allowed (0.0, inf)"]),
    ('Param("b", "kind", choices=("a", "c"))', ["parameter nx: got 'b', allowed one of a, c"]),
])
def test_a_parameter_default_outside_its_own_range_is_refused_when_loaded(tmp_path, param,
                                                                         words):
    script = tmp_path / "default.py"
    script.write_text(BAD_SCENE.replace('Param(8, "cells", lo=1)', param).replace(
        "REGIONS", 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0)').replace(", EXTRA", ""))
    from mmpc import SceneError, cases
    with pytest.raises(SceneError, match="default.py: the default of"):
        cases.load_case(script)
    refused(mmpc("run", script, "--out", tmp_path / "o"), "default.py", *words)
    refused(mmpc("cases", "--params", script), "default.py", *words)
    assert not (tmp_path / "o").exists()



@pytest.mark.parametrize("where,code", [("top", "0"), ("top", ""), ("scene", "3")])
def test_sys_exit_in_a_case_script_is_one_line_naming_it(tmp_path, where, code):
    body = BAD_SCENE.replace("import math", "import math\nimport sys")
    if where == "top":
        body += f"\n\nsys.exit({code})\n"
        words = [f"exit.py: loading it called sys.exit({code})", "does not exit"]
    else:
        body = body.replace("def scene(p):\n", f"def scene(p):\n    sys.exit({code})\n")
        words = ["exit.py: scene() called sys.exit(3)"]
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0)', *words,
                  name="exit.py", body=body)


LATE = '''
"""A frozen flow whose velocity f(x, y, t) breaks between the times it is tried at."""
import mmpc
from mmpc import Param

PARAMS = {"after": Param(0.06, "the time from which it raises", lo=0.0)}


def push(x, y, t):
    # the times tried before the run and for the Courant limit are multiples of 0.001; the
    # steps' midpoints (dt = 0.5 / 16 / 1) are not
    if t >= AFTER and abs(t * 1000 - round(t * 1000)) > 1e-6:
        raise ValueError(f"no wind at {t}")
    return 1.0 + 0.0 * x, 0.0 * y


def scene(p):
    return mmpc.Scene(
        name="late", grid=mmpc.Grid(0.0, 1.0, 0.0, 1.0, 16, 16),
        materials=[mmpc.Material("gas", mmpc.IdealGas(1.4))],
        regions=[mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0, velocity=push)],
        control=mmpc.Control(t_end=0.1, cfl=0.5, outputs=2),
        boundaries=mmpc.Boundaries("outflow", "outflow", "outflow", "outflow"),
        effects=mmpc.Effects(gas_dynamics=False))
'''


@pytest.mark.parametrize("after,kept", [(0.0, 0.0), (0.06, 0.05)])
def test_a_velocity_that_breaks_during_the_run_is_one_line_with_a_checkpoint(tmp_path, after,
                                                                            kept):
    """Broken in the first step (after=0) or after the first output (t = 0.05): one line naming
    the function and the time, status 1, the last checkpoint (the start's, or the output's)
    and a summary.json that records the failure; no lock left behind."""
    from mmpc.io import folder
    script = tmp_path / "late.py"
    script.write_text(LATE.replace("AFTER", repr(after)))
    out = tmp_path / "o"
    r = mmpc("run", script, "--out", out, "--quiet")
    assert r.returncode == 1, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in ("run failed", "ValueError: no wind", "late.py", "(push)", f"holds t = {kept:g}"):
        assert w in lines[0], lines[0]
    arrays, _ = folder.read_checkpoint(out)
    assert float(arrays["_t"]) == kept
    s = json.loads((out / "summary.json").read_text())
    assert not s["complete"] and "no wind" in s["failed"]
    assert s["t"] >= kept
    assert not (out / folder.LOCK).exists() or (out / folder.LOCK).read_text() == ""
    # the checkpoint is whole: a restart takes it (and breaks again at the same time)
    r = mmpc("run", "--restart", out, "--quiet")
    assert r.returncode == 1 and "no wind" in r.stderr


def test_overwrite_clears_the_previous_runs_pictures_and_export(tmp_path):
    out = tmp_path / "r"
    assert mmpc("run", "sod", "--out", out, *SMALL).returncode == 0
    assert mmpc("render", out).returncode == 0
    assert mmpc("export", out, "--format", "vtu").returncode == 0
    assert mmpc("export", out).returncode == 0
    mine = out / "export" / "notes.txt"  # not mmpc's: kept, and so is its folder
    assert (out / "density.png").is_file() and (out / "export" / "grid.h5").is_file()
    assert mmpc("run", "sod", "--out", out, *SMALL, "--overwrite").returncode == 0
    assert not list(out.glob("*.png")) and not (out / "export").exists()
    assert mmpc("export", out).returncode == 0
    mine.write_text("x")
    assert mmpc("run", "sod", "--out", out, *SMALL, "--overwrite").returncode == 0
    assert sorted(p.name for p in (out / "export").iterdir()) == ["notes.txt"]


def test_a_failing_analyse_says_so_on_the_last_line_with_status_1(tmp_path):
    """docs/decisions.md: a complete run whose analysis raised is status 1, and its line says
    the analysis failed instead of a bare "complete"."""
    out = tmp_path / "b"
    script = write_script(tmp_path / "fails.py", body=SCRIPT + "\n\ndef analyse(state, scene):"
                          "\n    raise ZeroDivisionError('no blast')\n")
    r = mmpc("run", script, "--out", out, "--set", "nx=8")
    assert r.returncode == 1, r.stderr
    assert "analysis failed" in r.stdout.splitlines()[0]
    line = r.stderr.strip()
    assert "\n" not in line and "analysis failed: ZeroDivisionError: no blast" in line
    s = json.loads((out / "summary.json").read_text())  # the summary is kept all the same
    assert s["complete"] and "analyse_failed" in s and s["errors"] == {}


def test_sys_exit_in_analyse_is_a_failed_analysis_not_the_status_of_mmpc(tmp_path):
    """sys.exit(0) in a case's analyse ended mmpc with status 0 and no summary.json: it is a
    failed analysis like any other (status 1, the summary kept)."""
    out = tmp_path / "b"
    script = write_script(tmp_path / "quits.py", body=SCRIPT + "\n\nimport sys\n\n\n"
                          "def analyse(state, scene):\n    sys.exit(0)\n")
    r = mmpc("run", script, "--out", out, "--set", "nx=8")
    assert r.returncode == 1, r.stderr
    assert "analysis failed: analyse() called sys.exit(0)" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] and "sys.exit(0)" in s["analyse_failed"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A finished 12^2 sod run to render and export (read only: tests copy it to change it)."""
    out = tmp_path_factory.mktemp("small") / "sod"
    assert mmpc("run", "sod", "--out", out, *SMALL, "--set", "outputs=2").returncode == 0
    return out


def test_render_into_a_folder_that_takes_no_files_is_one_line(small_run, tmp_path):
    refused(mmpc("render", small_run, "--out", "/proc/a.png"), "--out", "cannot write", "/proc")
    refused(mmpc("render", small_run, "--out", small_run / "density.png" / "x.png"), "--out")
    # decided (docs/decisions.md): a folder as --out gets FIELD.png inside it, a name without
    # a suffix gets .png (the path printed is the one written)
    r = mmpc("render", small_run, "--out", tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == str(tmp_path / "density.png")
    assert (tmp_path / "density.png").stat().st_size > 0
    assert not (tmp_path.parent / f"{tmp_path.name}.png").exists()
    r = mmpc("render", small_run, "--out", tmp_path / "pic")
    assert r.returncode == 0 and (tmp_path / "pic.png").is_file()


def test_a_run_into_a_folder_that_cannot_be_made_says_so(tmp_path):
    # not "0 MiB is free": /proc takes no new folders, and that is the reason given
    line = refused(mmpc("run", "sod", "--out", "/proc/x", *SMALL), "--out", "cannot create",
                   "/proc/x")
    assert "MiB" not in line and not os.path.exists("/proc/x")


def test_mmpc_run_of_a_name_is_a_type_error_naming_run_case():
    import mmpc as lib
    with pytest.raises(TypeError, match=r"expected an mmpc.Scene, got str.*run_case\('x'\)"):
        lib.run("x")


@pytest.mark.parametrize("fmt", ["xdmf", "vtu"])
def test_export_with_a_snapshot_missing_leaves_nothing_partial(small_run, tmp_path, fmt):
    import shutil
    run = tmp_path / "run"
    shutil.copytree(small_run, run)
    (run / "grid_0002.vtr").unlink()
    refused(mmpc("export", run, "--format", fmt), "grid_0002.vtr", "missing")
    assert not (run / "export").exists()
    # one that reads back damaged is found while writing: what was written goes again
    shutil.copy(run / "grid_0001.vtr", run / "grid_0002.vtr")
    (run / "grid_0001.vtr").write_bytes(b"<VTKFile")
    out = tmp_path / "mine"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    refused(mmpc("export", run, "--format", fmt, "--out", out), "grid_0001.vtr")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_a_restart_with_a_snapshot_deleted_is_refused(tmp_path):
    run = tmp_path / "run"
    assert mmpc("run", "sod", "--out", run, "--quiet", "--set", "nx=12",
                "--max-steps", "40").returncode == 0
    from mmpc.io import folder
    _, meta = folder.read_checkpoint(run)
    assert len(meta["entries"]) >= 2, meta["entries"]  # the test needs a snapshot past t = 0
    gone = run / meta["entries"][1][1]
    gone.unlink()
    before = (run / "run.pvd").read_text()
    refused(mmpc("run", "--restart", run), "--restart", gone.name, "missing")
    assert (run / "run.pvd").read_text() == before


@pytest.mark.parametrize("eos,words", [
    # rho0 c0^2 overflows: the pressure is inf (before: status 1 "time step 0.0" after the
    # first snapshot was written)
    ("mmpc.ThreeTerm(rho0=1.0, c0=1e200, n=4.0, gamma=1.4)", ["initial pressure", "not finite",
                                                              "64 of 64 cells", "material gas"]),
    # (rho / rho0)^n overflows for a tiny rho0
    ("mmpc.ThreeTerm(rho0=1e-300, c0=1.0, n=7.0, gamma=1.4)", ["not finite", "material gas"]),
])
def test_an_eos_that_overflows_at_the_start_is_refused_before_writing(tmp_path, eos, words):
    body = BAD_SCENE.replace('mmpc.Material("gas", mmpc.IdealGas(1.4))',
                             f'mmpc.Material("gas", {eos})')
    refused_scene(tmp_path, 'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0)', *words,
                  body=body)


@pytest.mark.parametrize("sets", [["cfl=1e-12"], ["t_end=1e12"]])
def test_a_run_that_would_never_end_is_refused_with_its_estimate(tmp_path, sets):
    """The first stable time step gives the steps the run needs: above 1e7 it is refused in one
    line with the estimate, nothing written; --long-run (or a --max-steps budget) runs it."""
    out = tmp_path / "o"
    args = ["run", "sod", "--out", out, "--quiet", "--set", "nx=12"]
    for kv in sets:
        args += ["--set", kv]
    line = refused(mmpc(*args), "the run needs about", "steps", "above the limit of 1e+07",
                   "--long-run")
    # the estimate is (t_end - t) / dt: at least 1e10 either way (sod's dt is ~1e-3 at 12 cells)
    assert float(line.split("about ")[1].split(" ")[0]) > 1e10
    assert not out.exists()
    r = mmpc(*args, "--long-run", "--max-steps", "3")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["steps"] == 3


def test_ctrl_c_outside_the_steps_is_one_line_and_130(monkeypatch):
    from mmpc import cli

    def interrupted(args):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "cmd_cases", interrupted)
    r = mmpc("cases")
    assert r.returncode == 130 and r.stderr == "mmpc: interrupted\n", r


@pytest.mark.parametrize("where", ["mmpc.scene", "mmpc.cases"])
def test_ctrl_c_while_the_command_imports_is_one_line_and_130(where):
    """The console script imports mmpc (numpy) before main() runs: a Ctrl-C there, played by an
    import hook raising KeyboardInterrupt at `where`, is one line and status 130."""
    code = textwrap.dedent(f"""
        import sys
        class Hook:
            def find_spec(self, name, path=None, target=None):
                if name == {where!r}:
                    raise KeyboardInterrupt
        sys.meta_path.insert(0, Hook())
        sys.argv[0] = "/usr/local/bin/mmpc"
        from mmpc.cli import main
        sys.exit(main(["cases"]))
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       timeout=60)
    assert r.returncode == 130 and r.stderr == "mmpc: interrupted\n", (r.returncode, r.stderr)
