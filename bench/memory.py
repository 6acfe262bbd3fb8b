"""Memory per cell of a single-material run: the peak resident memory of whole `mmpc run`s of
Noh's cylindrical implosion (every cell moving) at two sizes, one process each, and the bytes a
cell adds between them (the marginal cost: the interpreter, the libraries and the code cancel
out). Beside it, the bytes a cell of the step's own arrays holds (the state, the geometry and
the stages' work), counted from the solver. Writes its table into docs/performance.md.

    ./run bench memory                # 960, 1920 (40 steps each)
    ./run bench memory 480 960 --steps 20
    ./run bench memory --quick        # 80, 160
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


def peak_rss(n, steps, out):
    """Peak resident bytes of `mmpc run noh` at n^2 cells for `steps` steps (its whole process:
    painting, the steps, the snapshots and the checkpoint)."""
    cmd = [sys.executable, "-m", "mmpc.cli", "run", "noh", "--set", f"nx={n}", "--set",
           f"ny={n}", "--set", "geometry=cylindrical", "--max-steps", str(steps), "--out",
           out, "--overwrite"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "MMPC_THREADS": "1"})
    _, status, usage = os.wait4(proc.pid, 0)
    err = proc.stderr.read().decode()
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"mmpc run noh at {n}^2 failed: {err.strip().splitlines()[-1:]}")
    return usage.ru_maxrss * 1024  # kB on Linux


def array_bytes(n):
    out = subprocess.run([sys.executable, "-c", COUNT.format(n=n)], check=True,
                         capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("sizes", nargs="*", type=int)
    ap.add_argument("--steps", type=int, default=40)
    a = ap.parse_args(argv)
    sizes = a.sizes or ([80, 160] if a.quick else [960, 1920])
    if len(sizes) < 2:
        raise SystemExit("memory: give two sizes or more (the marginal cost is a difference)")
    table = _doc.Table("cells", "peak RSS MB", "marginal B/cell", "step arrays B/cell")
    rss = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            rss[n] = peak_rss(n, a.steps, os.path.join(tmp, f"noh{n}"))
    for k, n in enumerate(sizes):
        marginal = "" if k == 0 else \
            f"{(rss[n] - rss[sizes[k - 1]]) / (n * n - sizes[k - 1] ** 2):.0f}"
        table.row(f"{n}^2", f"{rss[n] / 1e6:.0f}", marginal, f"{array_bytes(n):.0f}")
    _doc.publish(a, "memory", f"`mmpc run noh --set geometry=cylindrical`, one thread, "
                 f"{a.steps} steps, N = {', '.join(map(str, sizes))}; marginal: the peak's "
                 f"growth per added cell from the size above", table)


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
