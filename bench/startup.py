"""What a whole `mmpc run` costs beyond its steps: the process's wall time against the run's own
step loop (summary.json wall_s: the steps, outputs and checkpoints) and the stages' sum (the
steps alone), the import of the command (`python -c "import mmpc.cli"`) and the painting of
the initial state per cell. Noh cylindrical, one thread, best of --repeat each (the import and
the painting at least 10). The processes run as after an install, with their bytecode cached
(a shell with PYTHONDONTWRITEBYTECODE set compiles every module of mmpc at each start: 40 ms
more here). Writes its table into docs/performance.md.

    ./run bench startup               # 960^2, 40 steps
    ./run bench startup 480 --steps 20
    ./run bench startup --quick       # 80^2
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _doc
from mmpc import cases
from mmpc.state import State


# the environment of an installed mmpc: bytecode written once and read at every start
USER_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def whole_run(n, steps, out):
    """(process wall s, summary wall_s, the stages' sum s) of one `mmpc run noh`."""
    cmd = [sys.executable, "-m", "mmpc.cli", "run", "noh", "--set", f"nx={n}", "--set",
           f"ny={n}", "--set", "geometry=cylindrical", "--max-steps", str(steps), "--out",
           str(out), "--overwrite"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env={**USER_ENV, "MMPC_THREADS": "1"})
    wall = time.perf_counter() - t0
    s = json.loads((Path(out) / "summary.json").read_text())
    return wall, s["wall_s"], sum(st["seconds"] for st in s["stages"])


def import_s():
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import mmpc.cli"], check=True, env=USER_ENV)
    return time.perf_counter() - t0


def paint_us_per_cell(n):
    scene = cases.prepare("noh", {"nx": n, "ny": n, "geometry": "cylindrical"}, "grid").scene
    t0 = time.perf_counter()
    State(scene)
    return (time.perf_counter() - t0) / (n * n) * 1e6


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("sizes", nargs="*", type=int)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    sizes = a.sizes or ([80] if a.quick else [960])
    table = _doc.Table("cells", "steps", "process s", "step loop s (wall_s)", "stages s",
                       "process / step loop", "import s", "painting us/cell")
    short = max(a.repeat, 10)  # the import (0.2 s) and the painting (0.1 s): noisy here
    import_s()  # the bytecode written (if it was not)
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            runs = [whole_run(n, a.steps, Path(tmp) / f"noh{n}") for _ in range(a.repeat)]
            proc, loop, stages = min(runs)
            imp = min(import_s() for _ in range(short))
            paint = min(paint_us_per_cell(n) for _ in range(short))
            table.row(f"{n}^2", a.steps, f"{proc:.2f}", f"{loop:.2f}", f"{stages:.2f}",
                      f"{proc / loop:.2f}", f"{imp:.2f}", f"{paint:.3f}")
    _doc.publish(a, "startup", f"`mmpc run noh --set geometry=cylindrical --max-steps "
                 f"{a.steps}`, one thread, best of {a.repeat} (the import and the painting of "
                 f"{short}, bytecode cached); N = "
                 f"{', '.join(map(str, sizes))}", table)


if __name__ == "__main__":
    main()
