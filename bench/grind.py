"""Grind time of the single-material solver step: ns per cell per step, one thread.

The seed's point blast (one material, r-z) at N x N cells; the loop of choose_dt + step is
timed after one warm-up step. Beside it, a memory-bandwidth baseline measured in the same run:
a NumPy copy moving the bytes the step's kernels read and write (ARRAY_PASSES full-grid arrays
of doubles, counted kernel by kernel below), so the ratio says how far the step is from
streaming its data once (CloverLeaf beside mmpc: bench/cloverleaf.py). Writes its table into
docs/performance.md.

    ./run bench grind                 # 120, 480, 960
    ./run bench grind 240 --steps 50
    ./run bench grind --quick         # 40, 80 (seconds)
"""
from __future__ import annotations

import time

import numpy as np

import _doc
from mmpc import cases
from mmpc.solver import Solver

# arrays read + written per step, kernel by kernel (cells, nodes and faces count alike):
ARRAY_PASSES = {
    "eos_viscosity_dt": 4 + 3,     # rho e ux uy -> p cs q
    "pdv_predict": 6 + 1,          # rho e p q ux uy -> p
    "accelerate": 5 + 2,           # rho p q ux uy -> ux1 uy1
    "face_fluxes": 4 + 2,          # ux uy ux1 uy1 -> vfx vfy
    "pdv_correct": 6 + 2,          # rho e p q vfx vfy -> rho e
    "advect_cells (x, y)": 2 * (4 + 4),   # rho e vfx vfy -> mfx efx rho e
    "advect_mom (x, y)": 2 * (6 + 3),  # rho u1 vf mf -> u1 dk (the work: a line, a window)
    "ke_to_cells (x, y)": 2 * (2 + 1),
}
PASSES = sum(ARRAY_PASSES.values())


def grind(n, steps):
    h = Solver(cases.prepare("blast", {"nx": n, "ny": n, "materials": 1, "ppc": 1},
                            "grid").scene)
    h.step(h.choose_dt(1e9))  # warm-up
    h.timer.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        h.step(h.choose_dt(1e9))
    wall = time.perf_counter() - t0
    return wall / (steps * n * n) * 1e9, h.timer


def bandwidth_ns(n, repeat=5):
    """ns per cell to copy PASSES/2 arrays of n^2 doubles (a copy reads and writes)."""
    nbytes = PASSES * 8 * n * n // 2
    src = np.ones(nbytes // 8)
    dst = np.empty_like(src)
    np.copyto(dst, src)
    best = 1e300
    for _ in range(repeat):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    return best / (n * n) * 1e9


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("sizes", nargs="*", type=int, help="cells per side (default 120 480 960)")
    ap.add_argument("--steps", type=int, default=None, help="steps per size (default ~2e7 cells)")
    a = ap.parse_args(argv)
    sizes = a.sizes or ([40, 80] if a.quick else [120, 480, 960])
    cells = 2e5 if a.quick else 2e7
    table = _doc.Table("cells", "steps", "mmpc ns/cell/step", "copy baseline ns/cell",
                       "mmpc / copy")
    timer = None
    for n in sizes:
        steps = a.steps or max(3, int(cells / (n * n)))
        ns, timer = grind(n, steps)
        bw = bandwidth_ns(n)
        table.row(f"{n}^2", steps, f"{ns:.1f}", f"{bw:.1f}", f"{ns / bw:.2f}")
    tot = sum(timer.seconds.values())
    share = sorted(timer.seconds.items(), key=lambda kv: -kv[1])
    table.note(f"Share of the step by stage at {sizes[-1]}^2: " +
               ", ".join(f"{name} {100 * sec / tot:.1f} %" for name, sec in share) + ".")
    _doc.publish(a, "grind", f"blast, one material, one thread, {PASSES} array passes a step; "
                 f"N = {', '.join(map(str, sizes))}, ~{cells:.0e} cell-steps each", table)


if __name__ == "__main__":
    main()
