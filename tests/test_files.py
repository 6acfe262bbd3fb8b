"""What a ParaView / pyvista / meshio user reads: one series with grids and particles, times in
every snapshot, particles that name their cell, exports from any working directory, pictures."""
import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from helpers import ROOT

MMPC = [sys.executable, "-m", "mmpc.cli"]


def mmpc(*args, cwd=None):
    return subprocess.run(MMPC + list(args), capture_output=True, text=True, cwd=cwd or ROOT,
                          timeout=300)


def one_line_refusal(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


def small_run(factory, case, n, outputs):
    """`mmpc run CASE` at n x n cells with `outputs` outputs, in a fresh folder."""
    out = factory.mktemp("files") / case
    r = mmpc("run", case, "--quiet", "--out", str(out), "--set", f"nx={n}", "--set", f"ny={n}",
             "--set", f"outputs={outputs}")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def cross_run(tmp_path_factory):
    """A small MPM cross with two outputs (a second or two)."""
    return small_run(tmp_path_factory, "cross", 16, 2)


def test_run_pvd_lists_grid_and_particles_at_each_time(cross_run):
    sets = {}
    for d in ET.parse(cross_run / "run.pvd").getroot().iter("DataSet"):
        sets.setdefault(float(d.get("timestep")), {})[d.get("part")] = d.get("file")
    s = json.loads((cross_run / "summary.json").read_text())
    assert sorted(sets) == pytest.approx([0.0, s["t_end"] / 2, s["t_end"]])
    assert max(sets) == s["t_end"]  # the last snapshot at exactly t_end
    for t, parts in sets.items():
        assert parts["0"].startswith("grid_") and parts["1"].startswith("particles_")
    import pyvista as pv
    reader = pv.get_reader(str(cross_run / "run.pvd"))
    assert reader.time_values == pytest.approx(sorted(sets))
    reader.set_active_time_value(reader.time_values[-1])
    mb = reader.read()
    kinds = sorted(type(b).__name__ for b in mb)
    assert kinds == ["PolyData", "RectilinearGrid"]
    for b in mb:  # every snapshot carries its time and the material names
        assert b.field_data["TimeValue"][0] == s["t_end"]
        assert list(b.field_data["material_names"]) == [m["name"] for m in s["materials"]]


def test_particles_name_the_cell_that_holds_them(cross_run):
    """cell_i, cell_j index the interior cell whose volume of the material the particle is
    part of: per cell, the particles' volumes add up to the cell's volume of the material
    (V_xi = sum V_p, docs/method.md), to round-off."""
    from mmpc.io import read_grid, read_points, read_series
    (t, grid), (tp, cloud) = read_series(cross_run)[-1], read_series(cross_run, part=1)[-1]
    assert t == tp
    g, p = read_grid(grid), read_points(cloud)
    x, y = g["x"], g["y"]
    i, j = p["cell_i"], p["cell_j"]
    assert i.min() >= 0 and j.min() >= 0 and i.max() < len(x) - 1 and j.max() < len(y) - 1
    names = json.loads((cross_run / "summary.json").read_text())["materials"]
    m = int(p["material"][0])
    V = np.zeros(g["density"].shape)
    np.add.at(V, (j, i), p["volume"])
    area = np.outer(np.diff(y), np.diff(x))
    vf = g[f"vf_{names[m]['name']}"]
    held = V > 0
    assert held.sum() > 10
    # round-off of a sum of a few particle volumes against the cell's fraction times its area
    assert np.abs(V - vf * area)[held].max() <= 1e-12 * area.max()


def test_export_from_a_relative_folder_keeps_fields_and_particle_times(cross_run, tmp_path):
    import shutil
    import meshio
    from mmpc.io import read_grid, read_series
    work = tmp_path / "w"
    shutil.copytree(cross_run, work / "run")
    r = mmpc("export", "run", "--format", "xdmf", cwd=work)
    assert r.returncode == 0, r.stderr
    series = read_series(work / "run")
    with meshio.xdmf.TimeSeriesReader(str(work / "run" / "export" / "grid.xdmf")) as rd:
        rd.read_points_cells()
        times = []
        for k in range(rd.num_steps):
            tk, pd, cd = rd.read_data(k)
            times.append(tk)
    assert times == [t for t, _ in series]
    assert np.array_equal(cd["density"][0], read_grid(series[-1][1])["density"].ravel())
    parts = read_series(work / "run" / "export" / "particles.pvd")
    assert [t for t, _ in parts] == times
    assert all(f.suffix == ".vtu" and f.exists() for _, f in parts)
    # a snapshot that reads back empty fails loudly
    series[-1][1].write_bytes(b"")
    one_line_refusal(mmpc("export", "run", "--out", "again", cwd=work), "empty")


def test_render_frames_the_data_and_refuses_missing_particles(cross_run, tmp_path):
    import matplotlib.image as mpimg
    png = tmp_path / "d.png"
    r = mmpc("render", str(cross_run), "--particles", "--out", str(png))
    assert r.returncode == 0, r.stderr
    img = mpimg.imread(png)[..., :3]
    # the figure follows the square domain within 800 x 800 (docs/decisions.md): the width is
    # the limit (the colour bar beside the data), the height shrinks to the picture
    assert img.shape[1] == 800 and 600 < img.shape[0] <= 800
    # the data sit inside a white frame: the border rows and columns are background
    assert img[:5].min() > 0.9 and img[:, :5].min() > 0.9 and img[-5:].min() > 0.9
    grid = tmp_path / "grid"
    assert mmpc("run", "sod", "--quiet", "--out", str(grid), "--set", "nx=40").returncode == 0
    one_line_refusal(mmpc("render", str(grid), "--particles"), "--particles", "no particles")
    line = mmpc("render", str(grid), "--out", str(tmp_path / "sod.png"))
    assert line.returncode == 0, line.stderr
    img = mpimg.imread(tmp_path / "sod.png")[..., :3]
    # a 1D run is a line plot, not a strip a few pixels high: dark pixels (the curve and the
    # axes) on many rows
    dark_rows = (img.min(axis=2) < 0.5).any(axis=1).sum()
    assert dark_rows > 300


def test_the_last_output_time_is_t_end_exactly():
    from mmpc import Control
    for t_end, n in ((0.45, 3), (7.08, 4), (0.1, 7), (1e-3, 9)):
        times = Control(t_end=t_end, outputs=n).output_times()
        assert times[-1] == t_end and len(times) == n
        assert all(a < b for a, b in zip(times, times[1:]))


@pytest.fixture(scope="module")
def vortex_run(tmp_path_factory):
    """A small MPM rotating disc, one output (a few seconds)."""
    return small_run(tmp_path_factory, "vortex", 32, 1)


@pytest.mark.parametrize("which", [
    "cross",  # translation: every box is where the painted shape is (docs/method.md, "Merging")
    pytest.param("vortex", marks=pytest.mark.xfail(
        strict=True, reason="docs/defects.md: a few particle centres end a step outside "
                            "their cell (25 of 1,367 in the disc at 32^2)"))])
def test_particle_centres_lie_in_their_cells(which, request):
    from mmpc.io import read_grid, read_points, read_series
    run = request.getfixturevalue(f"{which}_run")
    g = read_grid(read_series(run)[-1][1])
    p = read_points(read_series(run, part=1)[-1][1])
    x, y, i, j = g["x"], g["y"], p["cell_i"], p["cell_j"]
    assert np.all((p["x"] >= x[i]) & (p["x"] <= x[i + 1]))
    assert np.all((p["y"] >= y[j]) & (p["y"] <= y[j + 1]))
