"""A pure Lagrangian run (Effects(remap=False), `--set remap=false`): the mesh moves with the
flow, no remap stage runs. Against exact solutions, conservation, boundaries,
refusals, output and restart."""
import numpy as np
import pytest

from helpers import cli, refused_in_one_line, run_case
from mmpc import (Boundaries, Boundary, Control, Effects, Everywhere, Grid, IdealGas, Material,
                  Rect, Region, Scene, SceneError, run)
from mmpc.solver import Solver

ROUND = 1e-13  # sums over a few hundred cells of exactly cancelling terms


def test_sod_converges_and_conserves_to_round_off():
    # planar: the energy update uses the work of the very corner forces that accelerate the
    # nodes, so total energy is conserved to round-off; cell masses never change
    errs = []
    for n in (100, 200, 400):
        r = run_case("sod", nx=n, remap=False)
        s = r.summary
        assert abs(s["total_energy"] / s["total_energy0"] - 1) <= ROUND
        m0 = sum(m["mass0"] for m in s["materials"])
        assert abs(sum(m["mass"] for m in s["materials"]) / m0 - 1) <= ROUND
        errs.append(s["errors"]["L1_density"])
    # measured 0.0051 / 0.0028 / 0.0014: first order at the discontinuities, as the remap's
    # 0.0045 / 0.0025 / 0.0013
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print("Lagrangian Sod L1", errs, "orders", order)
    assert errs[-1] < 0.002 and np.all(order > 0.8)


def test_no_remap_stage_and_explain():
    from mmpc import cases
    sc = cases.prepare("sod", {"remap": "false"}).scene
    names = Solver.stage_names(sc)
    assert not any("advect" in n or "remap" in n or "sweep" in n for n in names)
    r = run(sc)
    ran = {st["name"] for st in r.summary["stages"]}
    assert not any("advect" in n or "sweep" in n or n.startswith("pdv") for n in ran)
    code, out, _ = cli("run", "sod", "--set", "remap=false", "--explain")
    assert code == 0 and "mesh_forces" in out and "advect" not in out


def test_two_materials_keep_a_sharp_contact():
    # sod2 (gammas 1.4 / 1.67): the interface lies on a face and stays there: never a mixed
    # cell; the contact is the moved face, within a tenth of a cell of the exact one
    r = run_case("sod2", remap=False)
    e = r.summary["errors"]
    assert e["mixed_cells"] == 0
    assert abs(e["contact_position"] - e["contact_position_exact"]) < 0.1 * 1.0 / 100
    assert abs(r.summary["total_energy"] / r.summary["total_energy0"] - 1) <= ROUND


def box(geometry="planar", sides=("wall", "wall", "wall", "wall"), e=2.5, nx=8, ny=8):
    return Scene(grid=Grid(0.0, 1.0, 0.0, 1.0, nx, ny, geometry),
                 materials=[Material("gas", IdealGas(1.4))],
                 regions=[Region(Everywhere(), "gas", 1.0, e)], control=Control(t_end=0.5),
                 boundaries=Boundaries(*sides), effects=Effects(remap=False))


def test_equilibria_stay_at_rest():
    # uniform gas at P = 1 in a closed box (planar, r-z with the axis), and against a pressure
    # side holding P = 1 outside (a wrong normal there would push or pull the gas)
    cases = [box(), box("axisymmetric", ("wall", "wall", "axis", "wall")),
             box(sides=("wall", Boundary("pressure", pressure=1.0), "wall", "wall"))]
    for sc in cases:
        r = run(sc)
        L = r.solver.moving_mesh
        assert np.abs(L.ux).max() <= 1e-12 and np.abs(L.uy).max() <= 1e-12
        assert np.abs(L.rho - 1.0).max() <= 1e-12


def test_pressure_side_drives_the_gas():
    # P = 2 outside the right side, 1 inside: the right side moves in (x velocity < 0 there),
    # and a free (outflow) side lets the gas out (x velocity > 0)
    pushed = run(box(sides=("wall", Boundary("pressure", pressure=2.0), "wall", "wall")))
    free = run(box(sides=("wall", "outflow", "wall", "wall")))
    pm, fm = pushed.solver.moving_mesh, free.solver.moving_mesh
    assert pm.ux[:, -1].max() < 0 and fm.ux[:, -1].min() > 0
    assert fm.X[:, -1].min() > 1.0 > pm.X[:, -1].max()


def test_rz_axial_flow_matches_planar():
    # Sod along the axis of an r-z strip: the flow is 1D in x, the r-z factors cancel, and the
    # run equals the planar one (area-weighted forces, volumes r x area)
    def tube(geometry):
        g = Grid(0.0, 1.0, 0.0, 0.02, 100, 2, geometry)
        e = lambda rho, p: p / (0.4 * rho)
        return Scene(grid=g, materials=[Material("gas", IdealGas(1.4))],
                     regions=[Region(Everywhere(), "gas", 0.125, e(0.125, 0.1)),
                              Region(Rect(0.0, 0.5, -1.0, 1.0), "gas", 1.0, e(1.0, 1.0))],
                     control=Control(t_end=0.2),
                     boundaries=Boundaries("wall", "wall",
                                           "axis" if geometry == "axisymmetric" else "wall",
                                           "wall"),
                     effects=Effects(remap=False))
    a, b = run(tube("planar")).solver.moving_mesh, run(tube("axisymmetric")).solver.moving_mesh
    assert np.abs(a.rho - b.rho).max() <= 1e-10
    assert np.abs(a.X - b.X).max() <= 1e-12


@pytest.mark.parametrize("args, word", [
    (["noh", "--set", "remap=false"], "inflow"),
    (["blast", "--set", "remap=false"], "particles"),
    (["shell", "--method", "grid", "--set", "remap=false"], "void"),
    (["blast", "--method", "grid", "--set", "remap=false"], "mixed"),
    (["cross", "--method", "grid", "--set", "remap=false"], "inflow"),
    (["sod", "--set", "remap=maybe"], "remap"),
])
def test_refusals_are_one_line_status_2(args, word, tmp_path):
    refused_in_one_line(["run", *args, "--out", str(tmp_path / "o")], word)
    assert not (tmp_path / "o").exists()  # refused before anything ran


def test_snapshots_are_moving_meshes_and_restart_is_exact(tmp_path):
    from mmpc import cases
    from mmpc.io import read_grid, read_series
    sc = cases.prepare("sod", {"remap": "false", "outputs": 3}).scene
    full = run(sc, tmp_path / "full")
    series = read_series(tmp_path / "full")
    assert all(str(f).endswith(".vts") for _, f in series)
    last = read_grid(series[-1][1])
    assert np.allclose(last["X"], full.solver.moving_mesh.X)
    assert last["density"].shape == (sc.grid.ny, sc.grid.nx)
    assert np.abs(last["X"] - read_grid(series[0][1])["X"]).max() > 0.01  # it moved
    run(sc, tmp_path / "part", max_steps=30)
    resumed = run(sc, tmp_path / "part", restart=True)
    assert np.array_equal(full.solver.moving_mesh.X, resumed.solver.moving_mesh.X)
    assert np.array_equal(full.solver.moving_mesh.rho, resumed.solver.moving_mesh.rho)


def test_render_and_export_a_moving_mesh(tmp_path):
    import meshio
    from postproc.export import export
    from postproc.render import render_raster
    from mmpc import cases
    sc = cases.prepare("sod2", {"remap": "false", "outputs": 2}).scene
    r = run(sc, tmp_path / "run")
    png = render_raster(tmp_path / "run", out=tmp_path / "d.png", size=(300, 300))
    assert png.stat().st_size > 3000
    files = export(tmp_path / "run", "vtu")
    m = meshio.read(files[-1])
    # the exported nodes are the moved ones
    assert np.allclose(m.points[:, 0].reshape(r.solver.moving_mesh.X.shape), r.solver.moving_mesh.X)
    with pytest.raises(SceneError, match="mesh moves"):
        export(tmp_path / "run", "xdmf")


def test_planar_corner_blast_stays_symmetric_with_hourglass_damping():
    # a hot square in the corner of a box with symmetry planes: strongly 2D. Without the
    # hourglass viscosity a mode grew from round-off and tangled the mesh at t = 0.46 (x-y
    # asymmetry 1e1 just before); with it the run ends symmetric, measured 4e-8, and the
    # hourglass work is in the compatible energy update, so total energy stays at round-off
    from mmpc import Numerics
    def sc(kappa):
        return Scene(grid=Grid(0.0, 1.0, 0.0, 1.0, 20, 20),
                     materials=[Material("gas", IdealGas(1.4))],
                     regions=[Region(Everywhere(), "gas", 1.0, 1e-3),
                              Region(Rect(0.0, 0.1, 0.0, 0.1), "gas", 1.0, 10.0)],
                     control=Control(t_end=0.5),
                     boundaries=Boundaries("symmetry", "wall", "symmetry", "wall"),
                     numerics=Numerics(hourglass=kappa), effects=Effects(remap=False))
    r = run(sc(0.1))
    L = r.solver.moving_mesh
    assert r.state.t == pytest.approx(0.5)
    assert np.abs(L.rho - L.rho.T).max() <= 1e-6 * L.rho.max()
    assert abs(r.summary["total_energy"] / r.summary["total_energy0"] - 1) <= ROUND
    with pytest.raises(FloatingPointError, match="tangled"):
        run(sc(0.0))
