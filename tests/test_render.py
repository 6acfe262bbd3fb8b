"""Off-screen rendering: the picture exists, fits the asked size and is not blank; what a
physicist reads in it (the exact solution, the window, r-z axes, particles, the aspect)."""
from types import SimpleNamespace

import numpy as np
import pytest

from helpers import run_case


def test_density_raster_png(tmp_path):
    out = tmp_path / "run"
    run_case("blast", out=out, method="grid", nx=40, ny=40, size=4.0, t_end=20.0, outputs=1)
    from postproc.render import render_raster
    png = render_raster(out, out=tmp_path / "d.png", size=(320, 240))
    import matplotlib.image as mpimg
    img = mpimg.imread(png)
    # a square domain in a 320 x 240 request: the height is the limit, the width follows
    assert img.shape[0] == 240 and 240 <= img.shape[1] <= 320
    assert img[..., :3].std() > 0.05  # not blank: a blast wave on a background


# (slow: a minute of runs; CI's wheel step runs `mmpc figures --quick` and checks its index and
# pictures exist, this checks each figure)
@pytest.mark.slow
def test_figures_quick_writes_every_figure_and_the_index(tmp_path):
    from postproc.figures import figures
    import matplotlib.image as mpimg
    index = figures(tmp_path / "fig", quick=True)
    text = index.read_text()
    pngs = sorted((tmp_path / "fig").glob("*.png"))
    names = {p.name for p in pngs}
    for f in ("cross_grid.png", "cross_mpm.png", "cross_pic.png", "shock1d.png",
              "blast_rho_r.png", "blast_section.png", "shell_mean_gas_density.png",
              "particle_counts.png"):
        assert f in names and f"]({f})" in text
    for p in pngs:
        img = mpimg.imread(p)
        assert img.shape[0] >= 200 and img.shape[1] >= 200
        assert img[..., :3].std() > 0.02, p.name  # not blank
    assert "paper" in text and "exact" in text  # the paper's figures beside ours


def test_export_xdmf_and_vtu_read_back_with_meshio(tmp_path):
    import meshio
    from mmpc import read_grid, read_series
    from postproc.export import export
    run = tmp_path / "run"
    run_case("cross", out=run, method="mpm", nx=20, ny=20, outputs=2)
    files = export(run, "xdmf", tmp_path / "x")
    times = []
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "x" / "grid.xdmf")) as r:
        points, cells = r.read_points_cells()
        for k in range(r.num_steps):
            t, pd, cd = r.read_data(k)
            times.append(t)
    series = read_series(run)
    assert times == [t for t, _ in series]
    g = read_grid(series[-1][1])
    assert np.allclose(cd["density"][0], g["density"].ravel())  # cells in VTK order
    assert cells[0].data.shape == (400, 4) and len(points) == 441
    p = meshio.read(tmp_path / "x" / "particles_0002.vtu")
    assert len(p.points) > 0 and "lineage" in p.point_data
    vt = export(run, "vtu", tmp_path / "v")
    m = meshio.read(tmp_path / "v" / "grid_0002.vtu")
    assert np.allclose(m.cell_data["density"][0], g["density"].ravel())
    # three grids, three particle clouds, and an index (.pvd) of each series
    assert len(files) > 2 and len(vt) == 8


# ---- pictures a physicist reads (issue 29): exact line, window, r-z labels, particles, aspect

def _capture(monkeypatch):
    """Keep the figure render_raster draws (tests read its axes after it is written)."""
    import importlib
    figs = []
    for name in ("postproc.render", "mmpc.postproc.render"):  # the tests' and the CLI's
        r = importlib.import_module(name)

        def keep(fig, out, dpi, save=r._save):
            figs.append(fig)
            save(fig, out, dpi)
        monkeypatch.setattr(r, "_save", keep)
    return figs


def _cli(*args):
    from helpers import cli
    code, out, err = cli(*[str(a) for a in args])
    return SimpleNamespace(returncode=code, stdout=out, stderr=err)


def test_shock1d_line_plot_draws_the_cases_exact_solution(tmp_path, monkeypatch):
    """The case's exact_line(p, x, t) is drawn beside the cells: rho 2 behind the shock at
    x = 4 t = 40, 1 ahead."""
    from postproc.render import render_raster
    out = tmp_path / "run"
    run_case("shock1d", out=out, method="grid", nx=50, outputs=1)
    figs = _capture(monkeypatch)
    render_raster(out, out=tmp_path / "s.png", size=(600, 400))
    ax = figs[-1].axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert "exact" in lines and "cells" in lines
    x, y = (np.asarray(v, float) for v in lines["exact"].get_data())
    assert x.min() <= 0.0 and x.max() >= 50.0
    assert np.all(y[x < 39.9] == 2.0) and np.all(y[x > 40.1] == 1.0)
    assert ax.get_xlabel() == "x"
    # the picture: the exact line's black shows in the plot's interior (the jump at x = 40)
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "s.png")[..., :3]
    X0, Y0, X1, Y1 = ax.get_window_extent().extents
    H = img.shape[0]
    col = int(X0 + (X1 - X0) * 40.0 / 50.0)
    strip = img[int(H - Y1) + 5:int(H - Y0) - 5, col - 2:col + 3]
    dark = (strip.max(axis=-1) < 0.5).any(axis=1)  # rows with a dark grey-to-black pixel
    assert dark.sum() > 0.5 * len(dark)  # a vertical black segment at the shock
    # the exact pressure too; a field the case has no exact answer for: no line
    render_raster(out, field="pressure", out=tmp_path / "p.png", size=(600, 400))
    assert "exact" in [ln.get_label() for ln in figs[-1].axes[0].get_lines()]
    render_raster(out, field="vf_gas", out=tmp_path / "v.png", size=(600, 400))
    assert "exact" not in [ln.get_label() for ln in figs[-1].axes[0].get_lines()]


def test_sod_line_plot_draws_the_exact_riemann_solution(tmp_path, monkeypatch):
    from postproc.render import render_raster
    out = tmp_path / "run"
    run_case("sod", out=out, nx=64, outputs=1)
    figs = _capture(monkeypatch)
    render_raster(out, out=tmp_path / "s.png", size=(500, 400))
    ln = [ln for ln in figs[-1].axes[0].get_lines() if ln.get_label() == "exact"]
    assert ln
    x, y = (np.asarray(v, float) for v in ln[0].get_data())
    assert y[0] == 1.0 and y[-1] == 0.125 and 0.2 < y[len(y) // 2] < 0.5


def test_exact_line_is_drawn_only_from_the_runs_own_unchanged_script(tmp_path, monkeypatch):
    """A Python scene's run (no script) and a run whose script changed since draw no exact
    line (the answer may not be this run's); the unchanged copy of a case script draws it."""
    import shutil
    from mmpc import run
    from helpers import ROOT, prepare
    from postproc.render import render_raster
    figs = _capture(monkeypatch)

    def labels(folder):
        render_raster(folder, out=tmp_path / "x.png", size=(400, 300))
        return [ln.get_label() for ln in figs[-1].axes[0].get_lines()]
    run(prepare("shock1d", method="grid", nx=40, outputs=1).scene, tmp_path / "py")
    assert "exact" not in labels(tmp_path / "py")
    script = tmp_path / "my_shock.py"
    shutil.copy(ROOT / "cases" / "shock1d.py", script)
    run_case(str(script), out=tmp_path / "s", method="grid", nx=40, outputs=1)
    assert "exact" in labels(tmp_path / "s")
    script.write_text(script.read_text() + "\n# changed\n")
    assert "exact" not in labels(tmp_path / "s")


@pytest.fixture(scope="module")
def blast_run(tmp_path_factory):
    """The blast (r-z) at 32 x 32 to t = 100 under MPM with peak_pressure on its particles:
    its wave fills about 1 % of the box."""
    out = tmp_path_factory.mktemp("blast") / "run"
    res = run_case("blast", out=out, nx=32, ny=32, outputs=1, history="peak_pressure")
    return out, res


def test_blast_is_cropped_to_its_wave_by_default_and_the_title_says_so(blast_run, tmp_path,
                                                                       monkeypatch):
    from mmpc import read_grid, read_series
    from postproc.render import render_raster
    out, res = blast_run
    figs = _capture(monkeypatch)
    render_raster(out, out=tmp_path / "d.png", size=(500, 500))
    ax = figs[-1].axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 == 0.0 and y0 == 0.0 and x1 < 10.0 and y1 < 10.0  # not the 20 x 20 box
    assert "cropped" in ax.get_title() and "--window 0 20 0 20" in ax.get_title()
    # the whole departed region is inside, with a margin
    g = read_grid(read_series(out)[-1][1])
    rho = g["density"]
    dev = np.abs(rho - 1.0)
    jj, ii = np.nonzero(dev > 1e-3 * dev.max())
    dx = 20.0 / 32
    assert (ii.max() + 1) * dx < x1 and (jj.max() + 1) * dx < y1
    assert res.summary["errors"]["shock_radius_exact"] < min(x1, y1)


def test_render_window_option(blast_run, tmp_path, monkeypatch):
    out, _ = blast_run
    figs = _capture(monkeypatch)
    r = _cli("render", out, "--window", 1, 6, "0", "2.5", "--out", tmp_path / "w.png")
    assert r.returncode == 0, r.stderr
    ax = figs[-1].axes[0]
    assert ax.get_xlim() == (1.0, 6.0) and ax.get_ylim() == (0.0, 2.5)
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "w.png")
    assert img.shape[1] == 800 and img.shape[0] < 500  # 5 : 2.5, the figure follows it
    for bad in (("0", "30", "0", "5"), ("5", "1", "0", "5"), ("a", "1", "0", "5"),
                ("0", "nan", "0", "5"), ("-1", "5", "0", "5")):
        r = _cli("render", out, "--window", *bad, "--out", tmp_path / "bad.png")
        line = r.stderr.strip()
        assert r.returncode == 2 and "\n" not in line, r.stderr
        assert "--window" in line and "[0, 20]" in line
    r = _cli("render", out, "--window", "0", "1", "0")
    assert r.returncode == 2 and "--window" in r.stderr
    assert not (tmp_path / "bad.png").exists()


def test_axisymmetric_runs_are_labelled_z_and_r(blast_run, tmp_path, monkeypatch):
    from postproc.render import render_raster
    out, _ = blast_run
    figs = _capture(monkeypatch)
    render_raster(out, out=tmp_path / "d.png", size=(400, 400))
    ax = figs[-1].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("z", "r")
    planar = tmp_path / "cross"
    run_case("cross", out=planar, method="grid", nx=16, ny=16, outputs=1)
    render_raster(planar, out=tmp_path / "c.png", size=(400, 400))
    ax = figs[-1].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x", "y")


def test_particles_thin_to_one_per_block_of_pixels():
    from postproc.render import thin
    # 256 x 256 particles on 200 x 200 pixels: one kept per 2 x 2 block
    x, y = np.meshgrid(np.arange(256) * 200 / 256, np.arange(256) * 200 / 256)
    keep = thin(x.ravel(), y.ravel(), 2.0)
    assert len(keep) == 100 * 100 and np.all(np.diff(keep) > 0)
    kx, ky = np.floor(x.ravel()[keep] / 2), np.floor(y.ravel()[keep] / 2)
    assert len(set(zip(kx, ky))) == len(keep)
    keep = thin(x.ravel(), y.ravel(), 0.5)  # finer than the particles: every one
    assert len(keep) == x.size


def test_peak_pressure_particles_tile_the_picture_instead_of_a_grey_lattice(blast_run,
                                                                           tmp_path,
                                                                           monkeypatch):
    """Coloured squares sized to the particles' spacing: the grey density beneath hardly shows
    (as 4 px dots on the lattice it showed between them, a grey pattern)."""
    from postproc.render import render_raster
    import matplotlib.image as mpimg
    out, res = blast_run
    figs = _capture(monkeypatch)
    png = render_raster(out, field="peak_pressure", particles=True, out=tmp_path / "p.png",
                        size=(500, 500), window=(0, 20, 0, 20))
    ax = figs[-1].axes[0]
    sc = [c for c in ax.collections if c.get_label() == "particles"]
    assert len(sc) == 1
    boxes = [p.vertices for p in sc[0].get_paths()]
    assert 0 < len(boxes) <= len(res.particles()["x"])
    img = mpimg.imread(png)[..., :3]
    X0, Y0, X1, Y1 = ax.get_window_extent().extents
    H = img.shape[0]
    data = img[int(H - Y1) + 2:int(H - Y0) - 2, int(X0) + 2:int(X1) - 2]
    grey = (np.ptp(data, axis=-1) < 0.03).mean()
    assert grey < 0.1, grey
    # each particle is drawn as its box: the ambient ones are the cell, 20 / 32 wide (a full
    # cell's four lattice boxes of one state and one peak are joined into it: docs/method.md,
    # "Merging", 1b)
    widths = np.array([np.ptp(v[:, 0]) for v in boxes])
    assert np.median(widths) == pytest.approx(20 / 32)


def test_many_particles_are_thinned_and_drawn_as_dots_coloured_by_the_field(tmp_path,
                                                                           monkeypatch):
    from postproc.render import render_raster
    import matplotlib.image as mpimg
    out = tmp_path / "run"
    # (origin_x keeps the 16 pieces of a cell apart: a label differs from piece to piece, and
    # the merge joins only pieces of one state and one history)
    res = run_case("cross", out=out, method="mpm", nx=64, ny=64, ppc=16, t_end=0.2,
                   outputs=1, history="origin_x")
    n = len(res.particles()["x"])
    figs = _capture(monkeypatch)
    png = render_raster(out, particles=True, out=tmp_path / "c.png", size=(300, 300))
    ax = figs[-1].axes[0]
    sc = [c for c in ax.collections if c.get_label() == "particles"][0]
    kept = len(sc.get_offsets())
    X0, Y0, X1, Y1 = ax.get_window_extent().extents
    assert 0 < kept < n / 10
    assert kept <= (X1 - X0) * (Y1 - Y0) / 36  # at most one per 6 x 6 pixels
    # coloured by the particles' own density (10, the top of the scale: viridis' yellow),
    # not white; the field shows between them
    import matplotlib
    face = np.median(sc.get_facecolors(), axis=0)
    assert np.allclose(face, matplotlib.colormaps["viridis"](1.0), atol=0.05)
    img = mpimg.imread(png)[..., :3]
    H = img.shape[0]
    data = img[int(H - Y1) + 2:int(H - Y0) - 2, int(X0) + 2:int(X1) - 2]
    assert (data.min(axis=-1) > 0.95).mean() < 0.01  # no white lattice


def test_figure_follows_the_domains_aspect(tmp_path):
    """A 7 : 3 domain in an 800 x 800 request: the figure is 800 wide and about 3/7 as tall,
    not half white."""
    import mmpc
    import matplotlib.image as mpimg
    from mmpc import (Circle, Control, Effects, Everywhere, Grid, IdealGas, Material, Region,
                      Scene)
    from postproc.render import render_raster
    scene = Scene(grid=Grid(0, 7, 0, 3, 28, 12), materials=[Material("a", IdealGas(1.4)),
                                                            Material("b", IdealGas(1.4))],
                  regions=[Region(Everywhere(), "a", 1.0, velocity=(1.0, 0.0)),
                           Region(Circle(2.0, 1.5, 1.0), "b", 3.0, velocity=(1.0, 0.0))],
                  control=Control(t_end=0.1, outputs=1), effects=Effects(gas_dynamics=False))
    mmpc.run(scene, tmp_path / "run")
    png = render_raster(tmp_path / "run", out=tmp_path / "d.png", size=(800, 800))
    img = mpimg.imread(png)[..., :3]
    assert img.shape[1] == 800 and 250 < img.shape[0] < 500
    white_rows = (img.min(axis=(1, 2)) > 0.99).mean()
    assert white_rows < 0.2
