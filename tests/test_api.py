"""mmpc.run_case from Python: interior arrays by name, particles, pyvista objects, an in-memory
series, and one-line errors for wrong arguments."""
import dataclasses

import numpy as np
import pytest

import mmpc


@pytest.fixture(scope="module")
def series():
    seen = []

    def keep(snap):
        seen.append((snap.t, snap.fields(), snap.particles()))

    res = mmpc.run_case("cross", nx=16, ny=16, outputs=3, on_output=keep)
    return res, seen


def test_fields_are_interior_arrays_whose_mass_is_the_summary_mass(series):
    res, _ = series
    f = res.fields()
    assert f["density"].shape == (16, 16) and f["velocity"].shape == (17, 17, 3)
    s = res.summary
    area = (12.0 / 16) ** 2  # the cross's 12 x 12 square on 16 x 16 cells
    for m in s["materials"]:
        mass = np.sum(f[f"vf_{m['name']}"] * f[f"density_{m['name']}"]) * area
        assert mass == pytest.approx(m["mass"], rel=1e-12)  # a sum in another order
    f["density"][...] = -1.0  # copies: the run's state is not touched
    assert res.fields()["density"].min() > 0


def test_particles_and_pyvista_objects_hold_the_same_data(series):
    res, _ = series
    p = res.particles()
    assert len(p["x"]) == res.summary["particles"]["final"] > 0
    grid, cloud = res.to_pyvista()
    assert grid.n_cells == 256 and cloud.n_points == len(p["x"])
    assert np.array_equal(grid.cell_data["density"], res.fields()["density"].ravel())
    assert np.array_equal(cloud.point_data["cell_i"], p["cell_i"])
    assert grid.field_data["TimeValue"][0] == res.summary["t"]


def test_the_in_memory_series_has_every_output_time(series):
    res, seen = series
    t_end = res.summary["t_end"]
    assert [t for t, _, _ in seen] == pytest.approx([0, t_end / 3, 2 * t_end / 3, t_end])
    assert seen[-1][0] == t_end
    assert np.array_equal(seen[-1][1]["density"], res.fields()["density"])
    # mass is carried between outputs (pure advection inside walls): the same at every time
    masses = [np.sum(f["density"]) for _, f, _ in seen]
    assert np.ptp(masses) <= 1e-12 * masses[0]


@pytest.mark.parametrize("kwargs,exc,word", [
    (dict(name_or_path=3), TypeError, "name_or_path"),
    (dict(name_or_path="cross", method="quantum"), mmpc.SceneError, "method"),
    (dict(name_or_path="cross", particles=True), TypeError, "particles"),
    (dict(name_or_path="cross", nx="many"), mmpc.SceneError, "nx"),
    (dict(name_or_path="cross", bogus=1), mmpc.SceneError, "bogus"),
    (dict(name_or_path="cross", max_steps=0), mmpc.SceneError, "max_steps"),
    (dict(name_or_path="cross", on_output=5), TypeError, "on_output"),
    (dict(name_or_path="nosuchcase"), mmpc.SceneError, "unknown case"),
])
def test_wrong_arguments_are_one_line(kwargs, exc, word):
    name = kwargs.pop("name_or_path")
    with pytest.raises(exc) as e:
        mmpc.run_case(name, **kwargs)
    msg = str(e.value)
    assert word in msg and "\n" not in msg


def _readme_blocks():
    import re
    from helpers import ROOT
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_the_readme_python_examples_run(tmp_path, monkeypatch):
    """The README's run_case example, its case script and its series reader, as written
    (the swirl scene is the slow test below)."""
    run_case_example, _, script, reader = _readme_blocks()
    monkeypatch.chdir(tmp_path)
    exec(compile(run_case_example, "README run_case", "exec"), {})
    (tmp_path / "disc.py").write_text(script)
    res = mmpc.run_case(str(tmp_path / "disc.py"), n=16)
    assert res.summary["complete"] and res.summary["method"] == "mpm"
    mmpc.run_case("cross", out="runs/cross", nx=16, ny=16, outputs=2)
    ns = {}
    exec(compile(reader, "README reader", "exec"), ns)
    assert ns["g"]["density"].shape == (16, 16) and len(ns["p"]["x"]) > 0
    assert type(ns["cloud"]).__name__ == "PolyData"


@pytest.mark.slow
def test_the_readme_scene_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(_readme_blocks()[1], "README scene", "exec"), ns)
    assert ns["r"].summary["complete"]
    # the dye is carried, not lost: its volume is the disc's (pi 0.15^2) to the painting's
    # accuracy on 64^2 cells
    assert ns["dye"].sum() / 64 ** 2 == pytest.approx(np.pi * 0.15 ** 2, rel=0.01)


def test_the_wheel_lists_every_package():
    """Every folder of mmpc/ with an __init__.py ships (a package missing from pyproject.toml
    builds a wheel that fails at import; .ci/wheel runs it, this finds it in a second)."""
    import tomllib
    from helpers import ROOT
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "mmpc").rglob("__init__.py")}
    assert found <= listed, found - listed
    assert set(cfg["package-dir"]) <= listed


def _dye_scene(method="mpm"):
    """A 16^2 disc of dye on particles (MPM unless told), the README's Python scene shrunk."""
    return mmpc.Scene(
        grid=mmpc.Grid(0, 1, 0, 1, 16, 16),
        materials=[mmpc.Material("water", mmpc.IdealGas(1.4)),
                   mmpc.Material("dye", mmpc.IdealGas(1.4))],
        regions=[mmpc.Region(mmpc.Everywhere(), "water", 1.0, velocity=(1.0, 0.5)),
                 mmpc.Region(mmpc.Circle(0.5, 0.5, 0.2), "dye", 2.0, velocity=(1.0, 0.5))],
        control=mmpc.Control(t_end=0.2, outputs=2), effects=mmpc.Effects(gas_dynamics=False),
        boundaries=mmpc.Boundaries("outflow", "outflow", "outflow", "outflow"),
        particles=mmpc.Particles(method, ("dye",), ppc=4))


def _recorded(out):
    import json
    from mmpc.io import folder
    _, meta = folder.read_checkpoint(out)
    return meta["method"], json.loads((out / "summary.json").read_text())["method"]


def test_the_method_on_record_is_the_one_that_ran(tmp_path):
    # mmpc.run used to write its own default, grid, into the checkpoint of an MPM scene
    r = mmpc.run(_dye_scene("mpm"), tmp_path / "own")
    assert _recorded(tmp_path / "own") == ("mpm", "mpm") and r.solver.part is not None
    # a method given to run replaces the scene's, and is what both files record
    r = mmpc.run(_dye_scene("mpm"), tmp_path / "pic", method="pic")
    assert _recorded(tmp_path / "pic") == ("pic", "pic") and r.solver.scene.method == "pic"
    r = mmpc.run(_dye_scene("mpm"), tmp_path / "grid", method="grid")
    assert _recorded(tmp_path / "grid") == ("grid", "grid") and r.solver.part is None
    with pytest.raises(mmpc.SceneError, match="no particle materials"):
        mmpc.run(dataclasses.replace(_dye_scene(), particles=mmpc.Particles()), method="mpm")


def test_a_python_scene_restarts_from_python_and_the_command_says_how(tmp_path):
    from helpers import cli
    sc, out = _dye_scene(), tmp_path / "part"
    whole = mmpc.run(sc, tmp_path / "whole")
    mmpc.run(sc, out, max_steps=3)
    code, _, err = cli("run", "--restart", str(out))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert "Python scene" in lines[0] and f"mmpc.run(scene, {str(out)!r}, restart=True)" in err
    resumed = mmpc.run(sc, out, restart=True)
    assert resumed.summary["steps"] == whole.summary["steps"]
    for k in ("rho", "e", "vf", "ux", "uy"):
        assert np.array_equal(getattr(resumed.state, k), getattr(whole.state, k)), k
    P, Q = resumed.solver.part, whole.solver.part
    assert P.n == Q.n and np.array_equal(P.x[:P.n], Q.x[:Q.n])
