"""Runs over several MPI processes (`mpiexec -n N mmpc run ...`, the `mpi` extra) against one
process: the same checkpoint (every field, ghosts included, the books, t, step) and the same
summary bit for bit; the refusals of what cannot be decomposed, one line from rank 0 with
every rank gone; and the decomposition's choice of blocks. The MPI runs are subprocesses
through the mpiexec of the mpich wheel in the environment (./run setup installs it)."""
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
from mmpc.geometry import G
from mmpc.parallel import choose, split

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


def final(out: Path):
    """The checkpoint's arrays, its metadata less the wall time, the summary less its clock."""
    with np.load(out / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "__meta__"}
        meta = json.loads(z["__meta__"].tobytes())
    meta.pop("wall_s")
    summ = json.loads((out / "summary.json").read_text())
    return arrays, meta, {k: v for k, v in summ.items() if k not in UNTIMED}


def assert_same_run(tmp_path, n, case, *args, ranks=()):
    """The case on n ranks (ranks: --ranks-x / --ranks-y) ends where one process ends, bit for
    bit; returns its summary."""
    one, many = tmp_path / "one", tmp_path / "many"
    code, _, err = cli("run", case, *args, "--out", str(one), "--quiet")
    assert code == 0, err
    code, out, err = mpi_run(n, ["run", case, *args, *ranks, "--out", str(many), "--quiet"])
    assert code == 0, err
    a1, m1, s1 = final(one)
    an, mn, sn = final(many)
    assert a1.keys() == an.keys()
    for k in a1:
        if k in FLOOR:
            assert an[k] == pytest.approx(a1[k], rel=1e-12, abs=0.0), k
        else:
            assert np.array_equal(a1[k], an[k]), k  # every field, ghosts included: bit for bit
    assert mn == m1
    assert sn.pop(FLOOR[1]) == pytest.approx(s1.pop(FLOOR[1]), rel=1e-12, abs=0.0)
    assert sn == s1  # totals per material, books, dt control, errors: the same numbers
    # the snapshots: the same series, each read back the same
    assert sorted(p.name for p in many.glob("grid_*.vtr")) == \
        sorted(p.name for p in one.glob("grid_*.vtr"))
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
], ids=["sod-x", "sod-y", "toro123-x"])
def test_a_two_rank_tube_is_the_one_process_tube_bit_for_bit(tmp_path, case, args):
    assert_same_run(tmp_path, 2, case, *args)


@needs_mpi
@pytest.mark.parametrize("args", [
    ["--method", "grid"],  # pure advection of two materials across the block edge
    ["--method", "grid", "--set", "gas_dynamics=on"],  # gas dynamics, inflow sides
], ids=["advection", "gas"])
def test_the_two_rank_cross_is_the_one_process_cross_and_keeps_each_material(tmp_path, args):
    summ = assert_same_run(tmp_path, 2, "cross", *args)
    # each material's mass: what is there plus what left is what there was, to round-off
    # (the remap moves mass between cells face by face; ~1e-16 per cell and step, summed
    # over 3600 cells with no systematic sign: far below 1e-12)
    assert booked_mass_error(summ) < 1e-12


@needs_mpi
def test_the_two_rank_blast_in_rz_is_the_one_process_blast(tmp_path):
    # box side 8: the shock (r ~ 6 at t = 100) crosses the block edge at r = 4
    summ = assert_same_run(tmp_path, 2, "blast", "--method", "grid", "--set", "nx=40",
                           "--set", "ny=40", "--set", "size=8")
    assert booked_mass_error(summ) < 1e-12  # as the cross: round-off of 1600 cells


# ------------------------------------------------------------------ refusals
@needs_mpi
@pytest.mark.parametrize("args,word", [
    (["sod", "--ranks-x", "3"], "--ranks-x"),  # 3 does not divide 2
    (["sod", "--ranks-x", "1", "--ranks-y", "1"], "--ranks-x x --ranks-y"),  # 1 x 1 != 2
    (["sod", "--set", "nx=3", "--ranks-x", "2"], "ghost layers"),  # a block 1 cell wide
    (["sod", "--set", "nx=1", "--set", "ny=1"], "one process per cell"),  # 2 ranks, 1 cell
    (["cross"], "particles"),  # MPM: particles do not migrate between ranks yet
    (["sod", "--set", "remap_order=3"], "remap_order"),  # PPM reads 3 cells past an edge
], ids=["not-dividing", "product", "thin", "more-ranks-than-cells", "particles", "ppm"])
def test_a_parallel_run_that_cannot_be_decomposed_is_refused_by_rank_0(tmp_path, args, word):
    out = tmp_path / "run"
    code, stdout, err = mpi_run(2, ["run", *args, "--out", str(out)], timeout=120)
    assert code == 2, err  # every rank exits with the refusal's status (none left waiting)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], err  # one line, from rank 0 only
    assert "Traceback" not in err and stdout == ""
    assert not out.exists()  # nothing written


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
], ids=["sod", "cross-2x2", "cross-gas-2x2", "blast-2x2", "blast-1-material"])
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


@needs_mpi
def test_a_two_rank_run_stopped_early_restarts_on_two_ranks_or_one_bit_for_bit(tmp_path):
    # the checkpoint is the whole grid's (rank 0 gathers it): a restart on any number of
    # processes continues the same run
    case = ["cross", "--method", "grid", "--set", "gas_dynamics=on"]
    ref = tmp_path / "ref"
    assert cli("run", *case, "--out", str(ref), "--quiet")[0] == 0
    a1, m1, s1 = final(ref)
    for n, where in ((2, tmp_path / "two"), (1, tmp_path / "one")):
        code, _, err = mpi_run(2, ["run", *case, "--out", str(where), "--quiet",
                                   "--max-steps", "30"])
        assert code == 0, err
        code, _, err = mpi_run(n, ["run", "--restart", str(where), "--quiet"])
        assert code == 0, err
        an, mn, sn = final(where)
        assert mn["step"] == m1["step"] > 30
        for k in a1:
            assert np.array_equal(a1[k], an[k]), (n, k)
        assert {k: v for k, v in sn.items() if k != "energy_floor_added"} == \
            {k: v for k, v in s1.items() if k != "energy_floor_added"}
