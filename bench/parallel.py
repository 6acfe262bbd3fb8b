"""Runs over MPI processes (`mpiexec -n N mmpc run`): the step time of the single-material blast
(grid-only) on 1 and 2 processes, strong (the same grid) and weak (the grid doubled along x
with the processes: a block of the same size per process), best of --repeat each, the runs
alternated (this machine's 2 cores are shared), and the machine's ceiling for two processes in
the same sitting: two independent one-process runs at once (they share the cores and the
memory bus, nothing else). A run's step time is rank 0's sum of its stage
times over the steps (the exchanges' waits included) over the steps. The fields are the one
process's bit for bit (tests/test_parallel.py).

Beyond this machine, a model of a cluster: each step's compute from the one-process grind
time here; the halo exchange from what a step sends, counted at 2 ranks (the exchanges per
step, the fields and layers each carries: the bytes scale with a block's edge), each message
costing the software overhead measured here (mmpc's exchange of a small halo between 2
ranks: packing, mpi4py, shared memory) plus a network's latency and bandwidth; the
reductions (the time step, the open sides' books, the finite-field guard) a latency per
doubling of the ranks. It gives the efficiency for 10^8 cells at 16, 256 and 4096 ranks.
Writes its table into docs/performance.md.

    ./run bench parallel [--repeat 3] [--steps 20] [--quick]
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import _doc

BIN = Path(sys.executable).parent
# a cluster's network (assumed, typical of an InfiniBand HDR100 fabric): one-way MPI latency
# and bandwidth per link
LATENCY = 1.5e-6  # s
BANDWIDTH = 12.5e9  # bytes / s
CLUSTER_CELLS = 10 ** 8
CLUSTER_RANKS = (16, 256, 4096)

# what a step sends, counted on each rank at its exit: every halo exchange (its axis and the
# fields it carries) and every reduction in the step
COUNT = """
import atexit, json, os, sys
from mmpc import cli
from mmpc.stages import boundaries
from mmpc.parallel import domain
calls = {"exchange": [], "reductions": 0}
real = boundaries.exchange_parts
def exchange_parts(cart, neighbours, parts, axis, G):
    if cart is not None and any(arrays for arrays, _, _ in parts):
        calls["exchange"].append([axis, sum(len(arrays) for arrays, _, _ in parts)])
    return real(cart, neighbours, parts, axis, G)
boundaries.exchange_parts = exchange_parts
for name in ("global_dt", "side_sums", "all"):
    def wrap(f):
        def counted(*a, **k):
            calls["reductions"] += 1
            return f(*a, **k)
        return counted
    setattr(domain.Domain, name, wrap(getattr(domain.Domain, name)))
rank = os.environ.get("PMI_RANK", "0")
atexit.register(lambda: open(sys.argv[1] + "." + rank, "w").write(json.dumps(calls)))
sys.exit(cli.main(sys.argv[2:]))
"""


# a message's software cost: mmpc's exchange of one field's 2 layers of 64 cells with the other
# of 2 ranks (numpy packing, mpi4py's Sendrecv, shared memory), over many calls
MESSAGE = """
import sys, time
import numpy as np
from mpi4py import MPI
from mmpc.parallel.exchange import exchange
w = MPI.COMM_WORLD
cart = w.Create_cart([1, 2], periods=[False, False], reorder=False)
nb = (None, 1, None, None) if w.rank == 0 else (0, None, None, None)
a = [np.zeros((68, 68))]
for k in range(2):
    n = 200 if k == 0 else 2000
    cart.Barrier()
    t = time.perf_counter()
    for _ in range(n):
        exchange(cart, nb, a, (2, 66, 2, 66), "x", False, 2)
    t = time.perf_counter() - t
if w.rank == 0:
    open(sys.argv[1], "w").write(str(t / n / 2))  # 2 messages an exchange (each way)
"""


def message_cost(tmp):
    script, out = f"{tmp}/message.py", f"{tmp}/message.txt"
    Path(script).write_text(MESSAGE)
    subprocess.run([str(BIN / "mpiexec"), "-n", "2", sys.executable, script, out], check=True,
                   capture_output=True, timeout=600)
    return float(Path(out).read_text())


def blast(n, nx, ny, steps, out, wrapper=None, mpm=False):
    """The run's summary: blast (one material, grid; mpm: two materials on particles, ppc 4) at
    nx x ny on n processes."""
    cmd = ([sys.executable, wrapper, out + ".count"] if wrapper else [str(BIN / "mmpc")])
    kind = (["--method", "mpm", "--set", "ppc=4"] if mpm else
            ["--method", "grid", "--set", "materials=1"])
    cmd += ["run", "blast", *kind, "--set", f"nx={nx}",
            "--set", f"ny={ny}", "--max-steps", str(steps), "--out", out, "--quiet",
            "--overwrite"]
    if n > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(n)] + cmd
    subprocess.run(cmd, check=True, capture_output=True, timeout=3600,
                   env={**os.environ, "MMPC_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    return json.loads(Path(out, "summary.json").read_text())


def together(nx, ny, steps, tmp):
    """The step times of two one-process runs started at once (this machine's ceiling for 2
    processes: they share no data, only the cores and the memory bus)."""
    procs, outs = [], []
    for k in range(2):
        out = f"{tmp}/together{k}"
        cmd = [str(BIN / "mmpc"), "run", "blast", "--method", "grid", "--set", "materials=1",
               "--set", f"nx={nx}", "--set", f"ny={ny}", "--max-steps", str(steps), "--out",
               out, "--quiet", "--overwrite"]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env={**os.environ, "MMPC_THREADS": "1"}))
        outs.append(out)
    for p in procs:
        if p.wait() != 0:
            raise SystemExit("parallel: a one-process run failed")
    return [step_time(json.loads(Path(o, "summary.json").read_text())) for o in outs]


def step_time(s, only=None):
    """Seconds per step from a summary's stage times (only: those whose name passes)."""
    return sum(st["seconds"] for st in s["stages"]
               if only is None or only(st["name"])) / s["steps"]


def communicates(name):
    return name.startswith("halo_") or name.startswith("book_")


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args(argv)
    strong = 120 if a.quick else 960
    weak = 60 if a.quick else 480
    mpm = 60 if a.quick else 480
    runs = [("strong", 1, strong, strong), ("strong", 2, strong, strong),
            ("weak", 1, weak, weak), ("weak", 2, 2 * weak, weak),
            ("mpm", 1, mpm, mpm), ("mpm", 2, mpm, mpm)]
    best, comm, parts = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.repeat):
            for kind, n, nx, ny in runs:
                s = blast(n, nx, ny, a.steps, f"{tmp}/run", mpm=kind == "mpm")
                t = step_time(s)
                if t < best.get((kind, n), math.inf):
                    best[(kind, n)] = t
                    comm[(kind, n)] = step_time(s, communicates)
                    parts[(kind, n)] = (s["particles"]["max"],
                                        step_time(s, lambda nm: nm.startswith("halo_particles")))
            t = max(together(weak, weak, a.steps, tmp))
            best["together"] = min(best.get("together", math.inf), t)
        wrapper = f"{tmp}/count.py"
        Path(wrapper).write_text(COUNT)
        s = blast(2, strong, strong, a.steps, f"{tmp}/count", wrapper)
        counted = json.loads(Path(f"{tmp}/count.count.0").read_text())
        overhead = min(message_cost(tmp) for _ in range(a.repeat))
    table = _doc.Table("blast, 1 material, grid", "1 process s/step", "2 processes s/step",
                       "speed-up", "efficiency", "halos and books s/step (2)")
    s1, s2 = best[("strong", 1)], best[("strong", 2)]
    table.row(f"strong: {strong}^2", f"{s1:.4f}", f"{s2:.4f}", f"{s1 / s2:.2f}",
              f"{s1 / s2 / 2:.0%}", f"{comm[('strong', 2)]:.4f}")
    w1, w2 = best[("weak", 1)], best[("weak", 2)]
    table.row(f"weak: {weak}^2 per process", f"{w1:.4f}", f"{w2:.4f}", "", f"{w1 / w2:.0%}",
              f"{comm[('weak', 2)]:.4f}")
    p1, p2 = best[("mpm", 1)], best[("mpm", 2)]
    table.row(f"strong, MPM ppc 4 (2 materials): {mpm}^2", f"{p1:.4f}", f"{p2:.4f}",
              f"{p1 / p2:.2f}", f"{p1 / p2 / 2:.0%}", f"{comm[('mpm', 2)]:.4f}")
    wt = best["together"]
    table.row(f"ceiling: two one-process {weak}^2 runs at once", f"{w1:.4f}", f"{wt:.4f}",
              f"{2 * w1 / wt:.2f}", f"{w1 / wt:.0%}", "")
    table.note(f"Against this machine's ceiling (two independent runs sharing its 2 cores and "
               f"memory bus): strong {s1 / s2 / (2 * w1 / wt):.0%}, weak {wt / w2:.0%}.")

    # the model: what one step sends, per exchange of a block with neighbours on all 4 sides
    steps = a.steps + 1  # (the start's halos and time step too)
    ex = counted["exchange"]
    calls = len(ex) / steps  # exchanges a step, each 2 messages (towards either neighbour)
    fields = sum(f for _, f in ex) / len(ex)  # fields per exchange, on average
    reductions = counted["reductions"] / steps
    grind = s1 / strong ** 2  # one process's seconds per cell-step
    model = ["| ranks (10^8 cells) | block | compute s/step | halo MB/step/rank | "
             "communication s/step | efficiency |", "|---|---|---|---|---|---|"]
    for P in CLUSTER_RANKS:
        side = math.sqrt(CLUSTER_CELLS / P)
        compute = grind * CLUSTER_CELLS / P
        # each exchange along an axis: 2 messages of fields x G = 2 layers x (side) doubles
        per_msg = fields * 2 * side * 8
        halo_bytes = 2 * calls * per_msg
        t_comm = (2 * calls * (overhead + LATENCY) + halo_bytes / BANDWIDTH
                  + reductions * (overhead + LATENCY * math.log2(P)))
        model.append(f"| {P} | {side:.0f}^2 | {compute:.3g} | {halo_bytes / 1e6:.2f} | "
                     f"{t_comm:.3g} | {compute / (compute + t_comm):.0%} |")
    table.note("The model of a cluster (10^8 cells, blocks of the same cells per rank):", "",
               *model)
    table.note(f"Counted at 2 ranks: {calls:.0f} halo exchanges a step ({fields:.1f} fields "
            f"each on average, 2 layers), {reductions:.0f} reductions a step; a message's "
            f"software cost here {overhead * 1e6:.1f} us (mmpc's exchange of 2 layers of 64 "
            f"cells between 2 ranks, packing and mpi4py included); grind {grind * 1e9:.0f} ns per cell-step (one "
            f"process, {strong}^2). The cluster: latency {LATENCY * 1e6:.1f} us, bandwidth "
            f"{BANDWIDTH / 1e9:.1f} GB/s (assumed), blocks square, every block with 4 "
            f"neighbours; a reduction costs a message plus a latency per doubling of the ranks.")
    # the particles' traffic: before each sweep a block sends the particles of its edge cells
    # along the sweep to both neighbours (parallel.particles.ghost_copies), every field of the
    # record and the strain, 8 bytes each
    from mmpc.particles import FIELDS, SCRATCH
    nmax, t_parts = parts[("mpm", 2)]
    per_cell = nmax / mpm ** 2
    record = 8 * (len(FIELDS) + len(SCRATCH))
    mb = lambda P: 4 * per_cell * math.sqrt(CLUSTER_CELLS / P) * record / 1e6
    traffic = ", ".join(f"{P} ranks {mb(P):.2f}" for P in CLUSTER_RANKS)
    table.note(f"Particles (the MPM blast, 2 ranks): {per_cell:.1f} a cell at most, a particle "
               f"{record} bytes (8 more a history variable); the particle halo stages "
               f"{t_parts * 1e3:.2f} ms a step ({t_parts / p2:.1%} of it). On the cluster's square blocks (10^8 cells, as "
               f"many particles a cell) a step's particle copies are 4 edges x a cell's "
               f"particles x the block's side: MB a step a rank: {traffic}.")
    _doc.publish(a, "parallel", f"best of {a.repeat}, {a.steps} steps each, 1 and 2 processes "
                 f"alternated, one thread each; strong {strong}^2, weak {weak}^2 per process, "
                 f"the MPM blast {mpm}^2", table)


if __name__ == "__main__":
    main()
