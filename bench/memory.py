"""Memory per cell of a single-material run: the peak resident memory of whole `mmpc run`s of
Noh's cylindrical implosion (every cell moving) at two sizes, on one process and on two
(`mpiexec -n 2`: each rank's peak, summed), and the bytes a cell adds between them (the marginal cost: the interpreter, the libraries and the code cancel
out). Beside it, the bytes a cell of the step's own arrays holds (the state, the geometry and
the stages' work), counted from the solver. Writes its table into docs/performance.md.

    ./run bench memory                # 960, 1920 (40 steps each)
    ./run bench memory 480 960 --steps 20
    ./run bench memory --quick        # 80, 160
    ./run bench memory --one          # one process only (without the mpi extra)
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import numpy as np

import _doc

# the solver's arrays per cell, counted in a child process (the parent stays small)
COUNT = """
import numpy as np
from mmpc import cases
from mmpc.solver import Solver
n = {n}
h = Solver(cases.prepare("noh", {{"nx": n, "ny": n, "geometry": "cylindrical"}}, "grid").scene)
seen, total = set(), 0
for owner in (h.state, h.state.geom, h.ws):
    for v in vars(owner).values():
        held = list(v) if isinstance(v, (list, tuple)) else [v]
        if not isinstance(v, (np.ndarray, list, tuple, dict)):  # a kernel's work object
            held += [getattr(v, k, None) for k in dir(v) if not k.startswith("_")]
        for a in held:
            if isinstance(a, np.ndarray):
                base = a if a.base is None else a.base
                if id(base) not in seen and isinstance(base, np.ndarray):
                    seen.add(id(base))
                    total += base.nbytes
print(total / (n * n))
"""


# each process's own peak, written at its exit (under mpiexec the launcher's wait sees only
# the largest of its children)
PEAK = """
import atexit, os, resource, sys
from mmpc import cli
rank = os.environ.get("PMI_RANK", "0")
atexit.register(lambda: open(sys.argv[1] + "." + rank, "w").write(
    str(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)))
sys.exit(cli.main(sys.argv[2:]))
"""


def peak_rss(n, steps, out, procs=1):
    """Peak resident bytes of each process of `mmpc run noh` at n^2 cells for `steps` steps on
    procs processes (mpiexec for more than one; the whole run: painting, the steps, the
    snapshots and the checkpoint)."""
    script = out + ".py"
    with open(script, "w") as f:
        f.write(PEAK)
    cmd = [sys.executable, script, out + ".rss", "run", "noh", "--set", f"nx={n}", "--set",
           f"ny={n}", "--set", "geometry=cylindrical", "--max-steps", str(steps), "--out",
           out, "--overwrite"]
    if procs > 1:
        cmd = [os.path.join(os.path.dirname(sys.executable), "mpiexec"), "-n", str(procs)] + cmd
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       env={**os.environ, "MMPC_THREADS": "1"})
    if p.returncode != 0:
        raise SystemExit(f"mmpc run noh at {n}^2 on {procs} failed: "
                         f"{p.stderr.strip().splitlines()[-1:]}")
    return [int(open(f"{out}.rss.{r}").read()) * 1024 for r in range(procs)]  # kB on Linux


def array_bytes(n):
    out = subprocess.run([sys.executable, "-c", COUNT.format(n=n)], check=True,
                         capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("sizes", nargs="*", type=int)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--one", action="store_true", help="one process only (no mpiexec)")
    a = ap.parse_args(argv)
    sizes = a.sizes or ([80, 160] if a.quick else [960, 1920])
    if len(sizes) < 2:
        raise SystemExit("memory: give two sizes or more (the marginal cost is a difference)")
    procs = [1] if a.one else [1, 2]
    table = _doc.Table("cells", "processes", "peak RSS MB (each)", "marginal B/cell",
                       "step arrays B/cell")
    rss = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            for N in procs:
                rss[n, N] = peak_rss(n, a.steps, os.path.join(tmp, f"noh{n}_{N}"), N)
    for N in procs:
        for k, n in enumerate(sizes):
            marginal = "" if k == 0 else \
                f"{(sum(rss[n, N]) - sum(rss[sizes[k - 1], N])) / (n * n - sizes[k - 1] ** 2):.0f}"
            each = " + ".join(f"{b / 1e6:.0f}" for b in rss[n, N])
            table.row(f"{n}^2", str(N), f"{sum(rss[n, N]) / 1e6:.0f}" + (
                f" ({each})" if N > 1 else ""), marginal,
                f"{array_bytes(n):.0f}" if N == 1 else "")
    _doc.publish(a, "memory", f"`mmpc run noh --set geometry=cylindrical`, one thread, "
                 f"{a.steps} steps, N = {', '.join(map(str, sizes))}, on "
                 f"{' and '.join(map(str, procs))} processes (the peaks of the ranks summed); "
                 f"marginal: the peak's growth per added cell from the size above", table)


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
