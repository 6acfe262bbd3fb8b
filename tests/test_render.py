"""Off-screen rendering: the picture exists, has the asked size and is not blank."""
import numpy as np

from helpers import run_case


def test_density_raster_png(tmp_path):
    out = tmp_path / "run"
    run_case("blast", out=out, method="grid", nx=40, ny=40, size=4.0, t_end=20.0, outputs=1)
    from postproc.render import render_raster
    png = render_raster(out, out=tmp_path / "d.png", size=(320, 240))
    import matplotlib.image as mpimg
    img = mpimg.imread(png)
    assert img.shape[:2] == (240, 320)
    assert img[..., :3].std() > 0.05  # not blank: a blast wave on a background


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
