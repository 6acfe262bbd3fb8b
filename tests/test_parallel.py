"""Runs over several MPI processes (`mpiexec -n N mmpc run ...`, the `mpi` extra) against one
process: the same checkpoint (every field, ghosts included, the books, t, step: the ranks'
pieces put together) and the same summary bit for bit; the snapshots (a .vtr piece per rank
and a .pvtr index) read back, by mmpc, vtk and pyvista, as the one-process .vtr; the
checkpoint's pieces and manifest, and restarts from them on the same and on other numbers of
ranks; the refusals of what cannot be decomposed, one line from rank 0 with every rank gone;
and the decomposition's choice of blocks. The MPI runs are subprocesses through the mpiexec of
the mpich wheel in the environment (./run setup installs it)."""
from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import booked_mass_error, cli, refused_in_one_line
from mmpc.geometry import G, ghosts
from mmpc.io import read_grid, read_series
from mmpc.parallel import Blocks, assemble, choose, split

BIN = Path(sys.executable).parent
MPIEXEC = BIN / "mpiexec" if (BIN / "mpiexec").exists() else shutil.which("mpiexec")
HAVE_MPI = importlib.util.find_spec("mpi4py") is not None and MPIEXEC is not None
needs_mpi = pytest.mark.skipif(not HAVE_MPI, reason="mpi4py or mpiexec not installed "
                                                    "(pip install '.[mpi]')")
# what may differ between two runs of the same case: the clock, the stage times, the command
UNTIMED = {"wall_s", "stages", "command"}
# the energy the kinetic-energy return's floor added: summed per rank, then over the ranks
# (docs/decisions.md): equal to round-off. Every term is >= 0, so regrouping a sum of n of
# them moves it by at most n * 2^-53 of itself: 1e-12 holds for up to ~9000 cells
FLOOR = ("_ke_floor", "energy_floor_added")


def mpi_run(n, args, timeout=300):
    """`mpiexec -n n mmpc ARGS` (status, stdout, stderr)."""
    p = subprocess.run([str(MPIEXEC), "-n", str(n), str(BIN / "mmpc"), *args],
                       capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def checkpoint_arrays(out: Path):
    """(arrays, metadata less the wall time) of a run folder's checkpoint: one process's
    checkpoint.npz, or a parallel run's pieces (checkpoint.json names them) put together into
    the whole grid's arrays (each piece's interior is checked against them on its own)."""
    if (out / "checkpoint.json").is_file():
        assert not (out / "checkpoint.npz").exists()  # the manifest replaced it
        man = json.loads((out / "checkpoint.json").read_text())
        pieces = []
        for r, p in enumerate(man["pieces"]):
            with np.load(out / p["file"]) as z:
                pieces.append({k: z[k] for k in z.files if k != "__meta__"})
        scene = _scene_of(man)
        whole = assemble(scene, *man["layout"], lambda r: pieces[r])
        blocks = Blocks.of(scene.grid.nx, scene.grid.ny, *man["layout"])
        G = ghosts(scene)
        for r, piece in enumerate(pieces):  # every block's interior is the whole grid's there
            k0, i0, ny, nx = blocks.block(r)
            assert man["pieces"][r]["block"] == [k0, i0, ny, nx]
            for k in ("rho", "e", "vf", "rho_m", "e_m"):
                assert np.array_equal(piece[k][..., G:G + ny, G:G + nx],
                                      whole[k][..., k0 + G:k0 + G + ny, i0 + G:i0 + G + nx])
            if "p_x" in piece:  # a rank's particles: in its own cells, in the run's order
                pk, pi, seq = piece["p_pk"], piece["p_pi"], piece["p_seq"]
                assert np.all((pk >= G) & (pk < G + ny) & (pi >= G) & (pi < G + nx))
                assert np.all(seq[1:] > seq[:-1])
        if "p_x" in whole:  # and every particle is one rank's
            assert sum(len(p["p_x"]) for p in pieces) == len(whole["p_x"])
        meta = {k: v for k, v in man.items() if k not in ("t", "ranks", "layout", "pieces")}
        assert man["t"] == float(whole["_t"]) and man["step"] == int(whole["_step"])
    else:
        assert not (out / "checkpoint.json").exists()
        with np.load(out / "checkpoint.npz") as z:
            whole = {k: z[k] for k in z.files if k != "__meta__"}
            meta = json.loads(z["__meta__"].tobytes())
    meta.pop("wall_s")
    return whole, meta


def _scene_of(meta):
    from mmpc import cases
    return cases.prepare(meta.get("script", meta["case"]), meta["params"], meta["method"],
                         None).scene


def final(out: Path):
    """The checkpoint's arrays, its metadata less the wall time, the summary less its clock."""
    arrays, meta = checkpoint_arrays(out)
    summ = json.loads((out / "summary.json").read_text())
    return arrays, meta, {k: v for k, v in summ.items() if k not in UNTIMED}


def assert_same_arrays(a1, an, where=""):
    assert a1.keys() == an.keys()
    for k in a1:
        if k in FLOOR:
            assert an[k] == pytest.approx(a1[k], rel=1e-12, abs=0.0), (where, k)
        else:
            assert np.array_equal(a1[k], an[k]), (where, k)  # ghosts included: bit for bit


def assert_same_series(one: Path, many: Path):
    """The snapshots of a parallel run read back as one process's: the same times in run.pvd,
    and each .pvtr (its pieces put together by VTK's reader) gives the one-process .vtr's
    coordinates and every cell and point array, bit for bit."""
    s1, sn = read_series(one), read_series(many)
    assert [t for t, _ in sn] == [t for t, _ in s1] and len(s1) > 1
    for (t, f1), (_, fn) in zip(s1, sn):
        assert f1.suffix == ".vtr" and fn.suffix == ".pvtr", (f1, fn)
        g1, gn = read_grid(f1), read_grid(fn)
        assert g1.keys() == gn.keys() and "density" in g1
        for k in g1:
            assert g1[k].shape == gn[k].shape and np.array_equal(g1[k], gn[k]), (fn, k)


def assert_same_run(tmp_path, n, case, *args, ranks=()):
    """The case on n ranks (ranks: --ranks-x / --ranks-y) ends where one process ends, bit for
    bit, and writes the same snapshots; returns its summary."""
    one, many = tmp_path / "one", tmp_path / "many"
    code, _, err = cli("run", case, *args, "--out", str(one), "--quiet")
    assert code == 0, err
    code, out, err = mpi_run(n, ["run", case, *args, *ranks, "--out", str(many), "--quiet"])
    assert code == 0, err
    a1, m1, s1 = final(one)
    an, mn, sn = final(many)
    assert_same_arrays(a1, an)
    # the series on record: the same times, each grid snapshot a parallel index
    e1, en = m1.pop("entries"), mn.pop("entries")
    assert en == [[t, g.replace(".vtr", ".pvtr"), p] for t, g, p in e1]
    assert mn == m1
    assert sn.pop(FLOOR[1]) == pytest.approx(s1.pop(FLOOR[1]), rel=1e-12, abs=0.0)
    assert sn == s1  # totals per material, books, dt control, errors: the same numbers
    assert_same_series(one, many)
    return sn


# ------------------------------------------------------------------ the decomposition
def test_blocks_split_the_cells_as_equally_as_they_can():
    assert split(10, 3) == [(0, 4), (4, 3), (7, 3)]
    assert split(200, 2) == [(0, 100), (100, 100)]
    for n, p in ((7, 7), (101, 4), (5, 1)):
        blocks = split(n, p)
        assert sum(s for _, s in blocks) == n and max(s for _, s in blocks) - min(
            s for _, s in blocks) <= 1
        assert all(o1 + s1 == o2 for (o1, s1), (o2, _) in zip(blocks, blocks[1:]))


def test_the_chosen_layout_balances_cells_keeps_blocks_square_and_ghost_wide():
    assert choose(60, 60, 4) == (2, 2)  # 30 x 30 blocks, not 15 x 60
    assert choose(200, 2, 2) == (2, 1)  # a tube along x is cut across x
    assert choose(2, 200, 2) == (1, 2)
    assert choose(120, 30, 4) == (4, 1)  # 30 x 30 blocks
    assert choose(100, 100, 3) in ((3, 1), (1, 3))
    # no block thinner than the ghost layers where it has a neighbour
    assert choose(3, 3, 2) is None  # 2 x 1 or 1 x 2: either way a block 1 cell wide
    assert choose(9, 4, 4) == (2, 2)  # 5 x 2 blocks; 1 x 4 would make them 1 cell tall
    assert min(s for _, s in split(4, 2)) == G


def test_one_process_refuses_a_layout_of_more_ranks():
    # without mpiexec the run is one process: 2 x 1 ranks is not its layout
    refused_in_one_line(["run", "sod", "--ranks-x", "2", "--out", "/nonexistent/x"],
                        "the run is one process")


# ------------------------------------------------------------------ bit for bit at 2 ranks
@needs_mpi
@pytest.mark.parametrize("case,args", [
    ("sod", []),  # along x: 2 x 1 blocks of 100 x 2, walls at both ends
    ("sod", ["--set", "direction=y", "--set", "nx=2", "--set", "ny=200"]),  # 1 x 2
    ("sod", ["--set", "problem=toro123"]),  # outflow ends: the books of the open sides
    # PPM: its stencils read three cells and four node masses past a face: four ghost layers
    ("sod", ["--set", "remap_order=3"]),
    ("sod", ["--set", "remap_order=3", "--set", "direction=y", "--set", "nx=2", "--set",
             "ny=200"]),
], ids=["sod-x", "sod-y", "toro123-x", "sod-ppm-x", "sod-ppm-y"])
def test_a_two_rank_tube_is_the_one_process_tube_bit_for_bit(tmp_path, case, args):
    assert_same_run(tmp_path, 2, case, *args)


@needs_mpi
@pytest.mark.parametrize("args", [
    ["--method", "grid"],  # pure advection of two materials across the block edge
    ["--method", "grid", "--set", "gas_dynamics=on"],  # gas dynamics, inflow sides
    # each material's PPM (ppm_material: five cells around the donor) across the edge
    ["--method", "grid", "--set", "gas_dynamics=on", "--set", "remap_order=3"],
], ids=["advection", "gas", "gas-ppm"])
def test_the_two_rank_cross_is_the_one_process_cross_and_keeps_each_material(tmp_path, args):
    summ = assert_same_run(tmp_path, 2, "cross", *args)
    # each material's mass: what is there plus what left is what there was, to round-off
    # (the remap moves mass between cells face by face; ~1e-16 per cell and step, summed
    # over 3600 cells with no systematic sign: far below 1e-12)
    assert booked_mass_error(summ) < 1e-12


@needs_mpi
@pytest.mark.parametrize("order", ["2", "3"], ids=["second-order", "ppm"])
def test_the_two_rank_blast_in_rz_is_the_one_process_blast(tmp_path, order):
    # box side 4: the shock (r ~ 2.5 at t = 100) crosses the block edge at r = 2
    summ = assert_same_run(tmp_path, 2, "blast", "--method", "grid", "--set", "nx=40",
                           "--set", "ny=40", "--set", "size=4", "--set", f"remap_order={order}")
    assert booked_mass_error(summ) < 1e-12  # as the cross: round-off of 1600 cells


# ------------------------------------------------------------------ refusals
@needs_mpi
@pytest.mark.parametrize("args,word", [
    (["sod", "--ranks-x", "3"], "--ranks-x"),  # 3 does not divide 2
    (["sod", "--ranks-x", "1", "--ranks-y", "1"], "--ranks-x x --ranks-y"),  # 1 x 1 != 2
    (["sod", "--set", "nx=3", "--ranks-x", "2"], "ghost layers"),  # a block 1 cell wide
    (["sod", "--set", "nx=1", "--set", "ny=1"], "one process per cell"),  # 2 ranks, 1 cell
    # PPM keeps four ghost layers: the 7 cells in blocks of 4 and 3 (enough for two) are refused
    (["sod", "--set", "nx=7", "--set", "remap_order=3", "--ranks-x", "2"], "4 ghost layers"),
], ids=["not-dividing", "product", "thin", "more-ranks-than-cells", "ppm-thin"])
def test_a_parallel_run_that_cannot_be_decomposed_is_refused_by_rank_0(tmp_path, args, word):
    out = tmp_path / "run"
    code, stdout, err = mpi_run(2, ["run", *args, "--out", str(out)], timeout=120)
    assert code == 2, err  # every rank exits with the refusal's status (none left waiting)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], err  # one line, from rank 0 only
    assert "Traceback" not in err and stdout == ""
    assert not out.exists()  # nothing written


SPLIT_SCENE = """
import mmpc
PARAMS = {}

def scene(p):
    return mmpc.Scene(
        name="split", grid=mmpc.Grid(0.0, 1.0, 0.0, 1.0, 8, 8),
        materials=[mmpc.Material("gas", mmpc.IdealGas(1.4)),
                   mmpc.Material("dye", EOS)],
        regions=[REGIONS], control=mmpc.Control(t_end=0.05, outputs=1))
"""
LEFT, RIGHT = "mmpc.Rect(0.0, 0.5, 0.0, 1.0)", "mmpc.Rect(0.5, 1.0, 0.0, 1.0)"


def _split_scene(tmp_path, regions, eos="mmpc.IdealGas(1.4)"):
    script = tmp_path / "split.py"
    script.write_text(SPLIT_SCENE.replace("REGIONS", regions).replace("EOS", eos))
    return script


@needs_mpi
@pytest.mark.parametrize("regions,eos,word", [
    # cells (6..7, k) uncovered: on rank 1, whose own index for the first is (2, 0)
    (f'mmpc.Region(mmpc.Rect(0.0, 0.7, 0.0, 1.0), "gas", 1.0, 1.0)', None, "cell (6, 0)"),
    # a region of neither block
    (f'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0), '
     f'mmpc.Region(mmpc.Circle(3.0, 0.5, 0.2), "dye", 2.0, 1.0)', None, "covers no cell"),
    # a pressure that overflows in rank 1's cells alone
    (f'mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0), mmpc.Region({RIGHT}, "dye", 1.0, 1.0)',
     "mmpc.ThreeTerm(rho0=1.0, c0=1e200, n=4.0, gamma=1.4)", "cell (4, 0)"),
], ids=["uncovered", "no-cell", "not-finite"])
def test_each_rank_paints_its_block_and_the_start_s_refusals_are_one_process_s(
        tmp_path, regions, eos, word):
    # each rank checks and paints its own block (docs/decisions.md, "Start"); what the blocks
    # find is put together, so the refusal is the one process's line, whole-grid indices and
    # counts included
    script = _split_scene(tmp_path, regions, eos or "mmpc.IdealGas(1.4)")
    code, _, err1 = cli("run", str(script), "--out", str(tmp_path / "one"), "--quiet")
    assert code == 2 and word in err1, err1
    code, _, err2 = mpi_run(2, ["run", str(script), "--ranks-x", "2", "--out",
                                str(tmp_path / "two"), "--quiet"], timeout=120)
    assert code == 2, err2
    assert err2.strip() == err1.strip()  # one line from rank 0, the one process's


@needs_mpi
def test_regions_that_each_miss_a_block_paint_as_one_process_paints(tmp_path):
    # each region covers no cell of one of the two blocks: no refusal, and the painted and run
    # state is the one process's bit for bit
    script = _split_scene(tmp_path, f'mmpc.Region({LEFT}, "gas", 1.0, 2.5), '
                                    f'mmpc.Region({RIGHT}, "dye", 0.125, 2.0)')
    assert_same_run(tmp_path, 2, str(script), ranks=("--ranks-x", "2"))


WHOLE_GRID = """
import json, sys
import numpy as np
from mmpc import cli, solver
from mmpc.geometry import Geometry
from mmpc.parallel import domain, world
events = []
init = Geometry.__init__
def geometry(self, grid, *a, **k):
    init(self, grid, *a, **k)
    if self.vol is not None and self.vol.shape == self.shape and \
            (self.nx, self.ny) == (grid.nx, grid.ny):
        events.append("whole")
Geometry.__init__ = geometry
step = solver.Solver.step
solver.Solver.step = lambda self, dt: events.append("step") or step(self, dt)
gather = domain.Domain.gather
domain.Domain.gather = lambda self, s: events.append("gather") or gather(self, s)
code = cli.main(sys.argv[2:])
open(sys.argv[1] + str(world().rank), "w").write(json.dumps(events))
sys.exit(code)
"""


@needs_mpi
def test_no_rank_holds_the_whole_grid_before_the_steps_end(tmp_path):
    # each rank paints its block, and the start's checks and totals sum one per-cell array at
    # a time (Domain.cell_sum): no whole-grid geometry or state exists before the last step,
    # none ever on the other ranks, and no whole state is gathered (at the end rank 0 gathers
    # the fields the analysis reads; the blast's analysis paints the initial state for the
    # exact solution's energy, a whole grid of its own: docs/decisions.md, "Runs over MPI")
    script = tmp_path / "whole.py"
    script.write_text(WHOLE_GRID)
    got = tmp_path / "events"
    p = subprocess.run([str(MPIEXEC), "-n", "2", sys.executable, str(script), str(got),
                        "run", "blast", "--method", "grid", "--set", "nx=24", "--set", "ny=24",
                        "--set", "t_end=2",
                        "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for r in (0, 1):
        ev = json.loads(Path(f"{got}{r}").read_text())
        last = len(ev) - 1 - ev[::-1].index("step") if r == 0 else len(ev)
        assert ev.count("step") > 3 and "whole" not in ev[:last] and "gather" not in ev, ev
    # a restart on another number of ranks: each rank takes its block's part of each piece
    run = tmp_path / "stopped"
    code, _, err = mpi_run(2, ["run", "blast", "--method", "grid", "--set", "nx=24", "--set",
                               "ny=24", "--set", "t_end=2", "--out", str(run), "--quiet",
                               "--max-steps", "5"])
    assert code == 0, err
    p = subprocess.run([str(MPIEXEC), "-n", "3", sys.executable, str(script), str(got) + "r",
                        "run", "--restart", str(run), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for r in (0, 1, 2):
        ev = json.loads(Path(f"{got}r{r}").read_text())
        last = len(ev) - 1 - ev[::-1].index("step") if r == 0 else len(ev)
        assert ev.count("step") > 3 and "whole" not in ev[:last] and "gather" not in ev, ev


# ------------------------------------------------------------------ 4 ranks (slow)
@needs_mpi
@pytest.mark.slow
@pytest.mark.parametrize("case,args", [
    ("sod", []),  # 4 x 1
    ("cross", ["--method", "grid"]),  # 2 x 2: the corner ghosts are the diagonal block's
    ("cross", ["--method", "grid", "--set", "gas_dynamics=on"]),
    ("blast", ["--method", "grid", "--set", "nx=40", "--set", "ny=40", "--set", "size=8"]),
    ("blast", ["--method", "grid", "--set", "nx=50", "--set", "ny=40", "--set", "size=8",
               "--set", "materials=1"]),
    # PPM at a corner of four blocks, and with the inflow sides of Noh
    ("cross", ["--method", "grid", "--set", "gas_dynamics=on", "--set", "remap_order=3"]),
    ("noh", ["--set", "nx=40", "--set", "ny=40", "--set", "remap_order=3"]),
], ids=["sod", "cross-2x2", "cross-gas-2x2", "blast-2x2", "blast-1-material", "cross-ppm-2x2",
        "noh-ppm-2x2"])
def test_a_four_rank_run_is_the_one_process_run_bit_for_bit(tmp_path, case, args):
    assert_same_run(tmp_path, 4, case, *args)


@needs_mpi
@pytest.mark.slow
def test_four_ranks_in_a_row_across_the_cross_are_the_one_process_run(tmp_path):
    assert_same_run(tmp_path, 4, "cross", "--method", "grid", "--set", "gas_dynamics=on",
                    ranks=("--ranks-x", "4"))


@needs_mpi
@pytest.mark.slow
def test_three_ranks_of_unequal_blocks_are_the_one_process_run(tmp_path):
    assert_same_run(tmp_path, 3, "blast", "--method", "grid", "--set", "nx=41", "--set",
                    "ny=40", "--set", "size=8", ranks=("--ranks-x", "3"))


# ------------------------------------------------------------------ particles over ranks
def _migrated(one: Path, axis: int, edge: int) -> float:
    """The particles' mass that went over the block edge at cell index `edge` (axis 0: cell_i,
    1: cell_j) in the one-process run, net, from its first particle snapshot to its last, over
    their whole mass (particles carry every material here, so what crossed went on them)."""
    from mmpc.io import read_points
    parts = read_series(one, part=1)
    a, b = read_points(parts[0][1]), read_points(parts[-1][1])
    key = "cell_i" if axis == 0 else "cell_j"
    beyond = lambda p: p["mass"][p[key] >= edge].sum()
    return abs(beyond(b) - beyond(a)) / a["mass"].sum()


def assert_same_particle_series(one: Path, many: Path):
    """Each particle snapshot of the parallel run (rank 0 writes the run's particles, in the
    run's order) is the one process's: the same arrays in the same order."""
    from mmpc.io import read_points
    s1, sn = read_series(one, part=1), read_series(many, part=1)
    assert [t for t, _ in sn] == [t for t, _ in s1] and len(s1) > 1
    for (_, f1), (_, fn) in zip(s1, sn):
        assert fn.suffix == ".vtp"
        a, b = read_points(f1), read_points(fn)
        assert a.keys() == b.keys() and len(a["x"]) > 0
        for k in a:
            assert np.array_equal(a[k], b[k]), (fn, k)


TWO_ON_PARTICLES = """
import mmpc
PARAMS = {}
METHOD = "mpm"

def scene(p):
    U = (1.0, 0.6)
    inflow = mmpc.Boundary("inflow", material="light", rho=1.0, e=0.0, velocity=U)
    return mmpc.Scene(
        name="two", grid=mmpc.Grid(0.0, 4.0, 0.0, 4.0, 24, 24),
        materials=[mmpc.Material("light", mmpc.IdealGas(1.4)),
                   mmpc.Material("dye", mmpc.IdealGas(1.4))],
        regions=[mmpc.Region(mmpc.Everywhere(), "light", 1.0, 0.0, velocity=U),
                 mmpc.Region(mmpc.Circle(1.3, 1.7, 0.7), "dye", 5.0, 0.0, velocity=U)],
        boundaries=mmpc.Boundaries(left=inflow, bottom=inflow, right="outflow", top="outflow"),
        # both materials on particles, named in the other order than the scene's
        particles=mmpc.Particles(method=METHOD, materials=("dye", "light"), ppc=4),
        control=mmpc.Control(t_end=1.5, outputs=2))
"""


PARTICLE_RUNS = [  # (ranks, case, args, --ranks-x, the axis across the edge checked)
    # pure advection: boxes split at the block edge, whole ones carried over it, pieces joined
    # (2 ranks: 1 x 2 blocks, their edge across y, unless --ranks-x; 4 ranks: 2 x 2)
    (2, "cross", ["--method", "mpm"], (), 1),
    (2, "cross", ["--method", "mpm", "--set", "gas_dynamics=on"], (), 1),
    (2, "cross", ["--method", "mpm", "--set", "gas_dynamics=on"], ("--ranks-x", "2"), 0),
    # r-z, particles in both gases, a history variable (its grid copy, its initial pressure)
    # (box side 4: the shock, r ~ 2.5 at t = 100, crosses the block edge at r = 2, or z = 2)
    (2, "blast", ["--method", "mpm", "--set", "nx=40", "--set", "ny=40", "--set", "size=4",
                  "--set", "history=peak_pressure,origin_x"], (), 1),
    (2, "blast", ["--method", "mpm", "--set", "nx=40", "--set", "ny=40", "--set", "size=4",
                  "--set", "history=peak_pressure,origin_x"], ("--ranks-x", "2"), 0),
    (2, "blast", ["--method", "mpm", "--set", "nx=40", "--set", "ny=40", "--set", "size=4",
                  "--set", "ppc=4", "--threads", "2"], (), 1),  # and two threads a rank
    # the corner of four blocks: a box split along x in one sweep, along y in the next
    (4, "cross", ["--method", "mpm"], (), 0),
    (4, "blast", ["--method", "mpm", "--set", "nx=40", "--set", "ny=40", "--set", "size=4",
                  "--set", "history=peak_pressure,origin_x"], (), 0),
    # four blocks in a row: at the start only the first holds the cross's particles
    (4, "cross", ["--method", "mpm"], ("--ranks-x", "4"), 0),
    (2, "cross", ["--method", "pic"], (), 1),
    # the band: cells enter and leave it by their neighbours' fractions across the edge, the
    # particles made there numbered as one process numbers them, history given back to the grid
    (2, "cross", ["--method", "mpm", "--particles", "band"], (), 1),
    # (box side 2: the hot gas's edge, and its band, reach the block edge at r = 1 by t ~ 80)
    (2, "blast", ["--method", "mpm", "--particles", "band", "--set", "nx=40", "--set", "ny=40",
                  "--set", "size=2", "--set", "history=peak_pressure"], (), 1),
    (4, "cross", ["--method", "mpm", "--particles", "band", "--set", "gas_dynamics=on"], (), 1),
    # two materials on particles, named out of the scene's order (the seeding's keys follow
    # the order they are seeded in), with inflow made into particles
    (2, "two", [], ("--ranks-x", "2"), 0),
    ]
PARTICLE_IDS = ["cross-mpm", "cross-mpm-gas", "cross-mpm-gas-x", "blast-mpm-history",
                "blast-mpm-history-x", "blast-mpm-ppc4-threads", "cross-mpm-2x2",
                "blast-history-2x2", "cross-mpm-4x1", "cross-pic", "cross-band",
                "blast-band-history", "cross-band-gas-2x2", "two-reversed"]
# (CI's time: these repeat what the others show in another direction or method)
PARTICLE_SLOW = {"cross-mpm-gas", "blast-mpm-history", "blast-history-2x2",
                 "blast-mpm-ppc4-threads", "cross-mpm-4x1", "cross-pic", "blast-band-history",
                 "cross-band-gas-2x2"}


@needs_mpi
@pytest.mark.parametrize("n,case,args,ranks,axis", [
    pytest.param(*r, id=i, marks=pytest.mark.slow if i in PARTICLE_SLOW else ())
    for r, i in zip(PARTICLE_RUNS, PARTICLE_IDS)])
def test_particles_over_ranks_are_the_one_process_particles_bit_for_bit(tmp_path, n, case,
                                                                        args, ranks, axis):
    # every field (ghosts included), every particle's record in the run's order (its id, its
    # lineage, its place in the store), the history, the books and the snapshots: the one
    # process's (docs/decisions.md, "Particles over MPI")
    if case == "two":
        case = str(tmp_path / "two.py")
        Path(case).write_text(TWO_ON_PARTICLES)
    summ = assert_same_run(tmp_path, n, case, *args, ranks=ranks)
    assert_same_particle_series(tmp_path / "one", tmp_path / "many")
    assert summ["particles"]["final"] > 0 and summ["particles"]["max"] >= summ["particles"]["final"]
    # the case moves particles between the blocks (else the test would show nothing)
    one = json.loads((tmp_path / "one" / "summary.json").read_text())
    edge = (one["nx"] if axis == 0 else one["ny"]) // (int(ranks[1]) if ranks else 2)
    assert _migrated(tmp_path / "one", axis, edge) > 1e-3
    assert booked_mass_error(summ) < 1e-12  # each material's mass to round-off (above)


@needs_mpi
@pytest.mark.slow
def test_the_shell_with_particles_at_two_ranks_is_the_one_process_shell(tmp_path):
    summ = assert_same_run(tmp_path, 2, "shell", "--method", "mpm", "--set", "nx=44",
                           "--set", "ny=44", "--set", "t_end=0.2")
    assert_same_particle_series(tmp_path / "one", tmp_path / "many")
    assert summ["complete"]


@needs_mpi
@pytest.mark.parametrize("first,then", [
    (2, 2), pytest.param(2, 1, marks=pytest.mark.slow), pytest.param(2, 3, marks=pytest.mark.slow),
    pytest.param(1, 2, marks=pytest.mark.slow)], ids=["2-on-2", "2-on-1", "2-on-3", "1-on-2"])
def test_a_particle_run_restarts_on_any_number_of_ranks_bit_for_bit(tmp_path, first, then):
    # the pieces hold each rank's particles (their cells in its block's indices); on another
    # decomposition each rank takes those in its cells out of every piece, in the run's order
    case = ["blast", "--method", "mpm", "--set", "nx=40", "--set", "ny=40", "--set", "size=4",
            "--set", "history=peak_pressure"]
    where = tmp_path / "run"
    (a1, m1, s1), (an, mn, sn) = _stopped_and_restarted(case, tmp_path / "ref", where, first,
                                                        then)
    assert mn["step"] == m1["step"] > 30 and "p_seq" in an
    assert_same_arrays(a1, an)
    assert {k: v for k, v in sn.items() if k != FLOOR[1]} == \
        {k: v for k, v in s1.items() if k != FLOOR[1]}


# ------------------------------------------------------------------ files of a parallel run
BLAST = ["blast", "--method", "grid", "--set", "nx=40", "--set", "ny=40", "--set", "size=8"]


@pytest.fixture(scope="module")
def blast_pair(tmp_path_factory):
    """The small blast (r-z) by one process and by 2 ranks: (one, many) run folders."""
    if not HAVE_MPI:
        pytest.skip("mpi4py or mpiexec not installed")
    base = tmp_path_factory.mktemp("blast_pair")
    one, many = base / "one", base / "many"
    code, _, err = cli("run", *BLAST, "--out", str(one), "--quiet")
    assert code == 0, err
    code, _, err = mpi_run(2, ["run", *BLAST, "--out", str(many), "--quiet"])
    assert code == 0, err
    return one, many


@needs_mpi
def test_each_rank_writes_its_piece_and_rank_0_the_index_that_vtk_reads(blast_pair):
    import xml.etree.ElementTree as ET
    one, many = blast_pair
    nx = ny = 40
    blocks = Blocks.of(nx, ny, *choose(nx, ny, 2))
    series = read_series(many)
    for j, (t, index) in enumerate(series):
        assert index.name == f"grid_{j:04d}.pvtr"
        root = ET.parse(index).getroot()
        assert root.get("type") == "PRectilinearGrid"
        grid = root.find("PRectilinearGrid")
        assert grid.get("WholeExtent") == f"0 {nx} 0 {ny} 0 0" and grid.get("GhostLevel") == "0"
        pieces = grid.findall("Piece")
        assert [p.get("Source") for p in pieces] == [f"grid_{j:04d}/piece_{r}.vtr"
                                                     for r in range(2)]
        for r, p in enumerate(pieces):  # point extents: a shared edge is in both pieces
            k0, i0, bny, bnx = blocks.block(r)
            assert p.get("Extent") == f"{i0} {i0 + bnx} {k0} {k0 + bny} 0 0"
            assert (index.parent / p.get("Source")).is_file()
        declared = {a.get("Name") for a in grid.find("PCellData")}
        assert declared == {k for k, v in read_grid(index.parent / pieces[0].get("Source")).items()
                            if k not in ("x", "y", "velocity")}
    # the one process's files are the one process's (no index, no pieces)
    assert not list(one.glob("*.pvtr")) and not list(one.glob("grid_*/"))


@needs_mpi
def test_pyvista_opens_the_parallel_series_as_the_one_process_series(blast_pair):
    import pyvista as pv
    one, many = blast_pair
    s1, sn = read_series(one), read_series(many)
    for (t, f1), (_, fn) in zip(s1, sn):  # each snapshot, through its .pvtr
        g1, gn = pv.read(f1), pv.read(fn)
        assert isinstance(gn, pv.RectilinearGrid) and gn.dimensions == g1.dimensions
        assert np.array_equal(gn.x, g1.x) and np.array_equal(gn.y, g1.y)
        assert set(gn.cell_data.keys()) == set(g1.cell_data.keys()) and len(g1.cell_data) > 5
        for k in g1.cell_data.keys():
            assert np.array_equal(gn.cell_data[k], g1.cell_data[k]), (fn, k)
        assert np.array_equal(gn.point_data["velocity"], g1.point_data["velocity"])
        assert np.array_equal(gn.field_data["TimeValue"], g1.field_data["TimeValue"])
    # and the series through run.pvd: the same times, the same grid at each
    r1, rn = pv.get_reader(one / "run.pvd"), pv.get_reader(many / "run.pvd")
    assert rn.time_values == r1.time_values
    for t in (r1.time_values[1], r1.time_values[-1]):
        r1.set_active_time_value(t)
        rn.set_active_time_value(t)
        b1, bn = r1.read()[0], rn.read()[0]
        for k in b1.cell_data.keys():
            assert np.array_equal(bn.cell_data[k], b1.cell_data[k]), (t, k)


@needs_mpi
def test_render_and_export_read_a_parallel_run_as_the_one_process_run(blast_pair, tmp_path):
    import matplotlib.image as mpimg
    import meshio
    one, many = blast_pair
    for d in (one, many):
        code, _, err = cli("render", str(d), "--out", str(tmp_path / f"{d.name}.png"))
        assert code == 0, err
    # the same data drawn the same way: the same picture, pixel for pixel
    assert np.array_equal(mpimg.imread(tmp_path / "one.png"), mpimg.imread(tmp_path / "many.png"))
    for d in (one, many):
        code, _, err = cli("export", str(d), "--format", "vtu", "--out", str(tmp_path / d.name))
        assert code == 0, err
    files = sorted(p.name for p in (tmp_path / "one").glob("grid_*.vtu"))
    assert len(files) == len(read_series(one)) and \
        files == sorted(p.name for p in (tmp_path / "many").glob("grid_*.vtu"))
    for name in files:
        m1, mn = meshio.read(tmp_path / "one" / name), meshio.read(tmp_path / "many" / name)
        assert np.array_equal(m1.points, mn.points)
        for k in m1.cell_data:
            assert np.array_equal(m1.cell_data[k][0], mn.cell_data[k][0]), (name, k)
    # XDMF: one mesh and the series' data, read through the .pvtr as through the .vtr
    data = {}
    for d in (one, many):
        code, _, err = cli("export", str(d), "--out", str(tmp_path / f"x_{d.name}"))
        assert code == 0, err
        with meshio.xdmf.TimeSeriesReader(str(tmp_path / f"x_{d.name}" / "grid.xdmf")) as rd:
            points, _ = rd.read_points_cells()
            data[d.name] = [points] + [rd.read_data(k) for k in range(rd.num_steps)]
    assert np.array_equal(data["one"][0], data["many"][0])
    assert len(data["one"]) == len(read_series(one)) + 1
    for (t1, _, c1), (tn, _, cn) in zip(data["one"][1:], data["many"][1:]):
        assert t1 == tn and c1.keys() == cn.keys()
        assert all(np.array_equal(c1[k][0], cn[k][0]) for k in c1)


@needs_mpi
def test_the_files_table_names_a_parallel_run_s_files_and_overwrite_clears_them(tmp_path):
    import re
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    table = readme[readme.index("## Files"):readme.index("Units are the scene's own")]
    out = tmp_path / "r"
    code, _, err = mpi_run(2, ["run", "sod", "--out", str(out), "--quiet", "--max-steps", "5"])
    assert code == 0, err
    names = set()
    for p in out.rglob("*"):
        if p.is_file():
            name = p.relative_to(out).as_posix()
            name = re.sub(r"checkpoint_\d{8}_\d+", "checkpoint_SSSSSSSS_R", name)
            names.add(re.sub(r"piece_\d+", "piece_R", re.sub(r"\d{4}", "NNNN", name)))
    assert {"grid_NNNN.pvtr", "grid_NNNN/piece_R.vtr", "checkpoint.json",
            "checkpoint_SSSSSSSS_R.npz"} <= names
    for name in names:
        assert f"`{name}`" in table, name
    # another run into the folder: refused, or with --overwrite every file of it cleared
    refused_in_one_line(["run", "sod", "--out", str(out), "--quiet"], "another run's files")
    code, _, err = cli("run", "sod", "--out", str(out), "--quiet", "--max-steps", "5",
                       "--overwrite")
    assert code == 0, err
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert left == sorted([".mmpc.lock", "checkpoint.npz", "run.pvd", "summary.json"]
                          + [f"grid_{j:04d}.vtr" for j in range(len(read_series(out)))]), left


COUNT_GATHERS = """
import json, sys
from mmpc import cli
from mmpc.parallel import domain, world
calls, fetched = [], []
gather, field = domain.Domain.gather, domain.Domain._gather_field
domain.Domain.gather = lambda self, state: calls.append(1) or gather(self, state)
def counted(self, state, name, into=None):
    if into is not None:  # (rank 0: a field of the whole grid put together)
        fetched.append(name)
    return field(self, state, name, into)
domain.Domain._gather_field = counted
code = cli.main(sys.argv[2:])
if world().rank == 0:
    open(sys.argv[1], "w").write(json.dumps([len(calls), fetched]))
sys.exit(code)
"""


@needs_mpi
def test_mmpc_run_gathers_only_the_fields_the_analysis_reads(tmp_path):
    # the snapshots and checkpoints are written from each rank's block, the summary's totals
    # and extremes are made from the blocks, and at the end rank 0 gathers the one field sod's
    # analysis reads (its density), as many times whatever the number of outputs: no whole
    # state is gathered (docs/decisions.md, "Runs over MPI", End)
    script = tmp_path / "count.py"
    script.write_text(COUNT_GATHERS)
    counts = {}
    for outputs in (2, 6):
        out, got = tmp_path / f"run{outputs}", tmp_path / f"count{outputs}.json"
        p = subprocess.run([str(MPIEXEC), "-n", "2", sys.executable, str(script), str(got),
                            "run", "sod", "--out", str(out), "--quiet", "--set",
                            f"outputs={outputs}"], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        assert len(read_series(out)) == outputs + 1
        counts[outputs] = json.loads(got.read_text())
    assert counts[2] == counts[6] == [0, ["rho"]], counts


EVERY_FIELD = TWO_ON_PARTICLES.replace(
    'ppc=4)', 'ppc=4, history="peak_pressure")').replace(
    '"light", 1.0, 0.0,', '"light", 1.0, 1.0,').replace(
    '"dye", 5.0, 0.0,', '"dye", 5.0, 2.0,') + """
import numpy as np

def analyse(state, scene):
    # every field the state holds, a total of each, and the whole-grid volumes and mass
    g, out = state.geom, {}
    for name in ("rho", "e", "p", "cs", "q", "ux", "uy", "vf", "rho_m", "e_m", "pband", "p0"):
        a = np.asarray(getattr(state, name), float)
        out[name] = float(np.sum(a * np.arange(a.size).reshape(a.shape) % 7))
    out["vol"], out["mass"] = float(np.sum(g.vol)), state.mass()
    return {"errors": out}


class Count:  # a monitor reading the particles
    def __init__(self):
        self.n = []
    def __call__(self, solver):
        self.n.append(solver.part.n)
    def diagnostics(self):
        return {"particles_seen": self.n}


def monitor():
    return Count()
"""


@needs_mpi
def test_an_analysis_reads_every_field_and_a_monitor_the_particles_over_mpi(tmp_path):
    # `mmpc run` over 2 ranks gathers a field when the analysis first reads it and the
    # particles when a monitor does (docs/decisions.md, "Runs over MPI", End): every field of
    # a two-material particle run with a history variable (its initial pressure, the band
    # marks as integers, each material's fractions), ghosts included, and the whole grid's
    # volumes are the one process's, and the monitor sees the run's particle count each step
    case = tmp_path / "every.py"
    case.write_text(EVERY_FIELD)
    one, two = tmp_path / "one", tmp_path / "two"
    assert cli("run", str(case), "--out", str(one), "--quiet")[0] == 0
    code, _, err = mpi_run(2, ["run", str(case), "--out", str(two), "--quiet"])
    assert code == 0, err
    a, b = (json.loads((d / "summary.json").read_text()) for d in (one, two))
    assert a["errors"] == b["errors"] and len(a["errors"]) == 14
    seen = a["diagnostics"]["particles_seen"]
    assert seen == b["diagnostics"]["particles_seen"] and len(seen) > 3 and seen[0] > 0


BREAKING_MONITOR = """
import mmpc
PARAMS = {}
METHOD = "grid"

def scene(p):
    return mmpc.Scene(
        name="badmon", grid=mmpc.Grid(0.0, 1.0, 0.0, 1.0, 16, 16),
        materials=[mmpc.Material("gas", mmpc.IdealGas(1.4))],
        regions=[mmpc.Region(mmpc.Everywhere(), "gas", 1.0, 1.0),
                 mmpc.Region(mmpc.Circle(0.5, 0.5, 0.2), "gas", 1.0, 10.0)],
        control=mmpc.Control(t_end=0.1, outputs=2))


class Breaks:  # a monitor that raises in step 3 (rank 0 runs it)
    def __init__(self):
        self.calls = 0
    def __call__(self, solver):
        self.calls += 1
        if self.calls > 3:
            raise ValueError("the monitor broke")
    def diagnostics(self):
        return {}


def monitor():
    return Breaks()
"""


@needs_mpi
def test_a_monitor_that_raises_on_rank_0_ends_every_rank_as_one_process_ends(tmp_path):
    # the monitor runs on rank 0; its exception is raised on every rank (Domain.on_root), so
    # no rank waits for rank 0's broadcast: the run ends with the one process's line and
    # status (it hung until killed before)
    case = tmp_path / "badmon.py"
    case.write_text(BREAKING_MONITOR)
    code1, _, err1 = cli("run", str(case), "--out", str(tmp_path / "one"), "--quiet")
    code2, _, err2 = mpi_run(2, ["run", str(case), "--out", str(tmp_path / "two"), "--quiet"],
                             timeout=120)
    assert code1 == code2 == 1
    line = err1.strip().replace(str(tmp_path / "one"), "DIR")
    assert "the monitor broke" in line and "(in step 3" in line
    assert err2.strip().replace(str(tmp_path / "two"), "DIR") == line


API_RESULT = """
import sys
import numpy as np
import mmpc
from mmpc.parallel import world
res = mmpc.run_case("cross", method="grid", nx=24, ny=24, gas_dynamics="on")
if world().rank == 0:
    np.savez(sys.argv[1], density=res.fields()["density"], errors=repr(res.summary["errors"]))
"""


@needs_mpi
def test_run_case_over_mpi_returns_the_whole_grid_on_rank_0(tmp_path):
    # from Python the Result on rank 0 holds the whole grid's state (gathered at the end):
    # the one process's fields bit for bit
    import mmpc
    script = tmp_path / "api.py"
    script.write_text(API_RESULT)
    got = tmp_path / "api.npz"
    p = subprocess.run([str(MPIEXEC), "-n", "2", sys.executable, str(script), str(got)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    one = mmpc.run_case("cross", method="grid", nx=24, ny=24, gas_dynamics="on")
    with np.load(got) as z:
        assert np.array_equal(z["density"], one.fields()["density"])
        assert str(z["errors"]) == repr(one.summary["errors"])


@needs_mpi
def test_a_parallel_checkpoint_is_a_piece_per_rank_named_by_its_manifest(tmp_path):
    import hashlib
    out = tmp_path / "run"
    code, _, err = mpi_run(2, ["run", *BLAST, "--out", str(out), "--quiet", "--max-steps", "75"])
    assert code == 0, err
    man = json.loads((out / "checkpoint.json").read_text())
    summ = json.loads((out / "summary.json").read_text())
    assert (man["step"], man["t"]) == (summ["steps"], summ["t"]) == (75, man["t"])
    assert man["ranks"] == 2 and man["layout"] == list(choose(40, 40, 2))
    blocks = Blocks.of(40, 40, *man["layout"])
    assert [p["file"] for p in man["pieces"]] == [f"checkpoint_00000075_{r}.npz"
                                                  for r in range(2)]
    for r, p in enumerate(man["pieces"]):
        data = (out / p["file"]).read_bytes()
        assert len(data) == p["bytes"] and hashlib.sha256(data).hexdigest() == p["sha256"]
        with np.load(out / p["file"]) as z:  # the block, ghosts included
            k0, i0, ny, nx = blocks.block(r)
            assert z["rho"].shape == (ny + 2 * G, nx + 2 * G)
            assert z["ux"].shape == (ny + 2 * G + 1, nx + 2 * G + 1)
            assert int(z["_step"]) == 75
    # the earlier checkpoints' pieces (the start's, the output's at step 60) are gone, and
    # no one-process checkpoint is written
    assert sorted(p.name for p in out.glob("checkpoint*")) == \
        ["checkpoint.json"] + [p["file"] for p in man["pieces"]]


def _output_steps(case_args):
    """The steps at which a case (as `mmpc run` args: the case, --method, --set) writes its
    outputs, from a one-process run in this process (no files)."""
    import mmpc
    from mmpc import cases
    name, method = case_args[0], case_args[case_args.index("--method") + 1]
    sets = cases.parse_sets([case_args[j + 1] for j, a in enumerate(case_args) if a == "--set"])
    case = cases.prepare(name, sets, method, None)
    steps = []
    mmpc.run(case.scene, None, method=case.method,
             on_output=lambda snap: steps.append(snap.solver.state.step))
    return steps


@needs_mpi
def test_a_two_rank_run_stopped_at_an_output_restarts_bit_for_bit(tmp_path):
    case = ["cross", "--method", "grid", "--set", "gas_dynamics=on"]
    at = _output_steps(case)[2]  # the second output after the start's
    one, whole, stopped = tmp_path / "one", tmp_path / "whole", tmp_path / "stopped"
    assert cli("run", *case, "--out", str(one), "--quiet")[0] == 0
    code, _, err = mpi_run(2, ["run", *case, "--out", str(whole), "--quiet"])
    assert code == 0, err
    code, _, err = mpi_run(2, ["run", *case, "--out", str(stopped), "--quiet",
                               "--max-steps", str(at)])
    assert code == 0, err
    man = json.loads((stopped / "checkpoint.json").read_text())
    assert man["step"] == at and len(man["entries"]) == 3  # stopped at the output
    code, _, err = mpi_run(2, ["run", "--restart", str(stopped), "--quiet"])
    assert code == 0, err
    a1, m1, s1 = final(one)
    for where in (whole, stopped):
        an, mn, sn = final(where)
        assert mn["step"] == m1["step"] > at
        assert_same_arrays(a1, an, where.name)
        assert sn.pop(FLOOR[1]) == pytest.approx(s1[FLOOR[1]], rel=1e-12, abs=0.0)
        assert sn == {k: v for k, v in s1.items() if k != FLOOR[1]}
    # the restarted run and the uninterrupted one: the same files, bit for bit (the floor's
    # per-rank sums included: each rank continues its own)
    aw, mw, sw = final(whole)
    ar, mr, sr = final(stopped)
    assert all(np.array_equal(aw[k], ar[k]) for k in aw) and sw == sr and mw == mr
    assert_same_series(one, stopped)


def _stopped_and_restarted(case, ref, where, first, then):
    """The case run whole by one process into ref, and into `where` on `first` ranks stopped
    at step 30, then restarted there on `then` ranks: (final(ref), final(where)); each run's
    checkpoint of its own kind (one process's checkpoint.npz, N ranks' manifest)."""
    assert cli("run", *case, "--out", str(ref), "--quiet")[0] == 0
    code, _, err = mpi_run(first, ["run", *case, "--out", str(where), "--quiet",
                                   "--max-steps", "30"])
    assert code == 0, err
    assert (where / ("checkpoint.json" if first > 1 else "checkpoint.npz")).is_file()
    code, _, err = mpi_run(then, ["run", "--restart", str(where), "--quiet"])
    assert code == 0, err
    return final(ref), final(where)


@needs_mpi
@pytest.mark.parametrize("first,then", [(2, 2), (2, 1), (2, 3), (1, 2)],
                         ids=["2-on-2", "2-on-1", "2-on-3", "1-on-2"])
def test_a_run_stopped_early_restarts_on_any_number_of_ranks_bit_for_bit(tmp_path, first, then):
    # the same decomposition reads each rank's piece; on another each rank takes its block's
    # part of every piece (one process: the whole grid; docs/decisions.md); one process writes checkpoint.npz, N ranks pieces
    # and the manifest, each removing the other kind (final() checks that one is left)
    case = ["cross", "--method", "grid", "--set", "gas_dynamics=on"]
    ref, where = tmp_path / "ref", tmp_path / "run"
    (a1, m1, s1), (an, mn, sn) = _stopped_and_restarted(case, ref, where, first, then)
    assert (where / ("checkpoint.json" if then > 1 else "checkpoint.npz")).is_file()
    assert mn["step"] == m1["step"] > 30
    assert_same_arrays(a1, an)
    assert {k: v for k, v in sn.items() if k != FLOOR[1]} == \
        {k: v for k, v in s1.items() if k != FLOOR[1]}
    # the series goes on in the restarted run's kind of snapshot; each reads back as one
    # process's
    kind = lambda n: ".pvtr" if n > 1 else ".vtr"
    series, s_ref = read_series(where), read_series(ref)
    assert {f.suffix for _, f in series} == {kind(first), kind(then)}
    assert series[0][1].suffix == kind(first) and series[-1][1].suffix == kind(then)
    for (_, f1), (_, fn) in zip(s_ref, series):
        g1, gn = read_grid(f1), read_grid(fn)
        assert g1.keys() == gn.keys() and all(np.array_equal(g1[k], gn[k]) for k in g1), fn


@needs_mpi
def test_a_damaged_or_foreign_piece_is_refused_and_unnamed_pieces_are_ignored(tmp_path):
    import shutil
    case = ["cross", "--method", "grid", "--set", "gas_dynamics=on"]
    ref, run = tmp_path / "ref", tmp_path / "run"
    code, _, err = mpi_run(2, ["run", *case, "--out", str(ref), "--quiet"])
    assert code == 0, err
    code, _, err = mpi_run(2, ["run", *case, "--out", str(run), "--quiet", "--max-steps", "30"])
    assert code == 0, err
    man = json.loads((run / "checkpoint.json").read_text())
    # a run killed after writing the next step's pieces, before its manifest: pieces the
    # manifest does not name are not the checkpoint (the restart reads the named ones), and
    # the next manifest removes them
    for r in range(2):
        shutil.copy(run / man["pieces"][1 - r]["file"], run / f"checkpoint_00000040_{r}.npz")
    saved = tmp_path / "saved"
    shutil.copytree(run, saved)
    code, _, err = mpi_run(2, ["run", "--restart", str(run), "--quiet"])
    assert code == 0, err
    aw, _, sw = final(ref)
    ar, _, sr = final(run)
    assert all(np.array_equal(aw[k], ar[k]) for k in aw) and sw == sr
    assert not (run / "checkpoint_00000040_0.npz").exists()
    # a piece of another rank (or step) in a piece's place, or a truncated piece: refused in
    # one line by rank 0, naming the piece, every rank gone (on the same ranks, and on others,
    # which read every piece)
    for n, damage in ((2, "swap"), (1, "truncate")):
        bad = tmp_path / f"bad_{damage}"
        shutil.copytree(saved, bad)
        p0, p1 = (bad / man["pieces"][r]["file"] for r in range(2))
        if damage == "swap":
            shutil.copy(p0, p1)
        else:
            p1.write_bytes(p1.read_bytes()[:1000])
        code, stdout, err = mpi_run(n, ["run", "--restart", str(bad), "--quiet"], timeout=120)
        assert code == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and p1.name in lines[0] and "damaged" in lines[0], err
        assert "Traceback" not in err and stdout == ""


def _ranks_of(folder: Path):
    """The pids of the processes running `mmpc run ... --out folder` (not the launcher)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if str(folder).encode() in argv and b"run" in argv and \
                not any(b"mpiexec" in a for a in argv[:2]):
            pids.append(int(d.name))
    return pids


@needs_mpi
@pytest.mark.parametrize("fault", ["kill-a-rank", "term-the-launcher"])
def test_a_fault_stops_every_rank_and_the_last_checkpoint_restarts_bit_for_bit(tmp_path, fault):
    # SIGKILL of one rank: the launcher (mpich's hydra) ends the others; SIGTERM to the
    # launcher: it passes the signal on and every rank stops after the same step with a
    # checkpoint (the runner's signal flag is agreed on by all ranks). Either way the
    # folder's last manifest names whole pieces of one step, and the restart ends where an
    # uninterrupted one-process run ends, bit for bit
    import os
    import signal
    import time
    case = ["cross", "--method", "grid", "--set", "gas_dynamics=on", "--set", "nx=120",
            "--set", "ny=120"]
    ref, where = tmp_path / "ref", tmp_path / "run"
    assert cli("run", *case, "--out", str(ref), "--quiet")[0] == 0
    a1, m1, s1 = final(ref)
    proc = subprocess.Popen([str(MPIEXEC), "-n", "2", str(BIN / "mmpc"), "run", *case,
                             "--out", str(where), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    man = where / "checkpoint.json"
    while time.monotonic() < deadline and proc.poll() is None:  # past the first output
        if man.exists() and json.loads(man.read_text())["step"] > 0:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before the fault (make it longer)"
    if fault == "kill-a-rank":
        ranks = _ranks_of(where)
        assert len(ranks) == 2, ranks
        os.kill(max(ranks), signal.SIGKILL)
    else:
        proc.send_signal(signal.SIGTERM)
    t0 = time.monotonic()
    proc.communicate(timeout=30)
    gone = time.monotonic() - t0
    assert proc.returncode != 0 and gone < 10, (proc.returncode, gone)  # within seconds
    for _ in range(50):  # every rank gone
        if not _ranks_of(where):
            break
        time.sleep(0.1)
    assert not _ranks_of(where)
    if fault == "term-the-launcher":
        assert json.loads((where / "summary.json").read_text())["stopped_by"] == "SIGTERM"
    code, _, err = mpi_run(2, ["run", "--restart", str(where), "--quiet"])
    assert code == 0, err
    an, mn, sn = final(where)
    assert mn["step"] == m1["step"]
    assert_same_arrays(a1, an)
    assert {k: v for k, v in sn.items() if k not in (FLOOR[1], "stopped_by")} == \
        {k: v for k, v in s1.items() if k not in (FLOOR[1], "stopped_by")}


@needs_mpi
@pytest.mark.parametrize("case", [
    ["noh", "--set", "geometry=cylindrical", "--set", "nx=40", "--set", "ny=40"],
    ["noh", "--set", "geometry=axisymmetric", "--set", "nx=40", "--set", "ny=40"],
    ["sod", "--set", "problem=toro123", "--set", "t_end=0.15", "--set", "nx=200"],
    ["blast", "--method", "grid", "--set", "nx=40", "--set", "ny=40", "--set", "size=4.0",
     "--set", "t_end=20.0", "--set", "ambient_energy=1e-12"],
    pytest.param(["shell", "--method", "grid", "--set", "nx=44", "--set", "ny=44", "--set",
                  "t_end=0.55"], marks=pytest.mark.slow),
    # the PPM hard cases (tests/stability/test_hard_cases_ppm.py) on their four ghost layers
    ["noh", "--set", "geometry=axisymmetric", "--set", "nx=40", "--set", "ny=40", "--set",
     "remap_order=3"],
    ["sod", "--set", "problem=toro123", "--set", "t_end=0.15", "--set", "nx=200", "--set",
     "remap_order=3"],
    ["blast", "--method", "grid", "--set", "nx=40", "--set", "ny=40", "--set", "size=4.0",
     "--set", "t_end=20.0", "--set", "ambient_energy=1e-12", "--set", "remap_order=3"],
    pytest.param(["shell", "--method", "grid", "--set", "nx=44", "--set", "ny=44", "--set",
                  "t_end=0.55", "--set", "remap_order=3"], marks=pytest.mark.slow),
], ids=["noh-cylindrical", "noh-rz", "toro123", "sedov-near-zero-ambient", "shell-rebound",
        "noh-rz-ppm", "toro123-ppm", "sedov-near-zero-ambient-ppm", "shell-rebound-ppm"])
def test_the_grid_hard_cases_at_two_ranks_end_where_one_process_ends(tmp_path, case):
    # tests/stability checks these (the grid-only hard cases) after every step in one
    # process; at 2 ranks every field of the end (ghosts included) and every total is the
    # one process's bit for bit, so what those checks hold, holds here (the shell goes past
    # its peak compression into the rebound, with void outside)
    summ = assert_same_run(tmp_path, 2, *case)
    assert summ["complete"]


SEDOV = ["blast", "--set", "nx=40", "--set", "ny=40", "--set", "size=4.0", "--set", "t_end=20.0",
         "--set", "ambient_energy=1e-12"]


@needs_mpi
@pytest.mark.parametrize("case", [
    SEDOV + ["--method", "mpm"],
    SEDOV + ["--method", "mpm", "--particles", "band"],
    pytest.param(["square", "--method", "mpm", "--set", "ratio=1e4", "--set", "nx=40", "--set",
                  "ny=40"], marks=pytest.mark.slow),
    pytest.param(["square", "--method", "pic", "--set", "ratio=1e4", "--set", "nx=40", "--set",
                  "ny=40"], marks=pytest.mark.slow),
    # the shell's band crosses the block edge from the start (made from the painted fractions
    # beyond the edge, as one process makes it)
    ["shell", "--method", "mpm", "--particles", "band", "--set", "nx=44", "--set", "ny=44",
     "--set", "t_end=0.1"],
    pytest.param(["shell", "--method", "mpm", "--particles", "band", "--set", "nx=44", "--set",
                  "ny=44", "--set", "t_end=0.55"], marks=pytest.mark.slow),
], ids=["sedov-near-zero-ambient-mpm", "sedov-near-zero-ambient-band", "square-1e4-mpm",
        "square-1e4-pic", "shell-band-start", "shell-rebound-band"])
def test_the_particle_hard_cases_at_two_ranks_end_where_one_process_ends(tmp_path, case):
    # tests/stability's particle hard cases (a near-vacuum ambient, a density ratio of 1e4, the
    # shell's rebound in the band), smaller: at 2 ranks every field, every particle and every
    # total is the one process's bit for bit, so what those checks hold holds here
    summ = assert_same_run(tmp_path, 2, *case)
    assert_same_particle_series(tmp_path / "one", tmp_path / "many")
    assert summ["complete"]
