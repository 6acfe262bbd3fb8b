"""CloverLeaf serial beside mmpc, measured in one sitting: ns per cell per step, one thread each.

CloverLeaf_Serial (UK-MAC's serial Fortran CloverLeaf 1.3, not part of this repository) runs its
bm_short deck (`InputDecks/clover_bm_short.in` of the checkout, with x_cells, y_cells and
end_step set to this run's size and steps) in a temporary folder; its time is the wall clock it
reports itself at the end of the run (clover.out: every step, its field summaries included) over
steps x cells. mmpc runs Noh cylindrical (cases/noh.py, the grid method, one thread) at the same
size and steps, its choose_dt + step loop timed after one warm-up step as in bench/grind.py. The
two are alternated run by run, best of --repeat each.

--source names a CloverLeaf_Serial checkout whose `clover_leaf` executable is built (default: the
environment variable CLOVERLEAF_SRC); the compiler and switches shown are those recorded in that
executable. Without one, or if it fails, the block says CloverLeaf was not measured and why, and
gives mmpc's times alone. Writes its table into docs/performance.md.

    ./run bench cloverleaf --source DIR       # 960, 1920; 40 steps, best of 3
    ./run bench cloverleaf 480 --steps 20
    ./run bench cloverleaf --quick            # 120, 240 (seconds)
"""
from __future__ import annotations

import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

import _doc
from mmpc import cases
from mmpc.solver import Solver

DECK = Path("InputDecks") / "clover_bm_short.in"
EXE = "clover_leaf"


class NotMeasured(Exception):
    """Why CloverLeaf gives no time (one line)."""


def find_cloverleaf(source):
    """(executable, bm_short deck text) of a CloverLeaf_Serial checkout, or NotMeasured."""
    if not source:
        raise NotMeasured("no CloverLeaf_Serial checkout given (--source or CLOVERLEAF_SRC)")
    src = Path(source).expanduser()
    if not src.is_dir():
        raise NotMeasured(f"the CloverLeaf source {src} is not a folder")
    exe = src / EXE
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        raise NotMeasured(f"no built {EXE} executable in {src}")
    if not (src / DECK).is_file():
        raise NotMeasured(f"no {DECK} in {src}")
    return exe.resolve(), (src / DECK).read_text()


def deck(text, n, steps):
    """The bm_short deck `text` with x_cells = y_cells = n and end_step = steps (each key set
    where the deck sets it; a deck without one of them is refused)."""
    for key, value in (("x_cells", n), ("y_cells", n), ("end_step", steps)):
        text, k = re.subn(rf"(?m)^(\s*{key}\s*=\s*)\S+", rf"\g<1>{value}", text)
        if k != 1:
            raise NotMeasured(f"the bm_short deck sets {key} {k} times, not once")
    return text


def wall_clock(out_text):
    """The wall clock CloverLeaf reports when it finishes (clover.out), in seconds."""
    m = re.search(r"Clover is finishing\s+Wall clock\s+([-+0-9.EeDd]+)", out_text)
    if not m:
        raise NotMeasured("clover.out has no final 'Wall clock' line")
    return float(m.group(1).replace("D", "E").replace("d", "e"))


def compiler_line(exe):
    """The compilers and switches recorded in the executable (.GCC.command.line, written with
    -frecord-gcc-switches; else the .comment section's compiler version)."""
    data = Path(exe).read_bytes()
    keep = re.compile(r"^(-O\S*|-march=\S+|-f(?!intrinsic-modules-path|pre-include|"
                      r"asynchronous-unwind-tables)\S+)$")
    units = {}
    for m in re.finditer(rb"GNU (Fortran|C)\w* ([0-9.]+) ([^\0]*)", data):
        lang, version = m.group(1).decode(), m.group(2).decode()
        flags = [f for f in m.group(3).decode(errors="replace").split() if keep.match(f)]
        units.setdefault((lang, version, " ".join(flags)), None)
    if units:
        parts = [f"{'gfortran' if lang == 'Fortran' else 'gcc'} {version} {flags}".strip()
                 for lang, version, flags in units]
        omp = "OpenMP" if any("-fopenmp" in p for p in parts) else "no OpenMP"
        return "; ".join(parts) + f" ({omp}; switches as recorded in the executable)"
    m = re.search(rb"GCC: \(([^\0]*)", data)
    version = m.group(0).decode(errors="replace") if m else "compiler unknown"
    return f"{version} (its switches are not recorded in the executable)"


def source_version(source):
    try:
        rev = subprocess.run(["git", "-C", str(source), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return ""
    return f" at commit {rev.stdout.strip()}" if rev.returncode == 0 and rev.stdout.strip() \
        else ""


def clover_ns(exe, deck_text, n, steps, work):
    """One CloverLeaf run of the deck at n x n cells for `steps` steps in a fresh folder under
    `work`: (ns per cell per step from its own wall clock, its version line)."""
    run_dir = Path(tempfile.mkdtemp(prefix=f"clover{n}_", dir=work))
    (run_dir / "clover.in").write_text(deck(deck_text, n, steps))
    try:
        p = subprocess.run([str(exe)], cwd=run_dir, capture_output=True, text=True,
                           timeout=3600)
    except (OSError, subprocess.SubprocessError) as err:
        raise NotMeasured(f"{EXE} did not run at {n}^2: {err}") from None
    out = run_dir / "clover.out"
    text = out.read_text() if out.is_file() else ""
    if p.returncode != 0 or not text:
        last = (p.stderr.strip().splitlines() or p.stdout.strip().splitlines() or ["?"])[-1]
        raise NotMeasured(f"{EXE} failed at {n}^2 (exit {p.returncode}): {last.strip()}")
    version = re.search(r"Clover Version\s+(\S+)", text)
    return wall_clock(text) / (steps * n * n) * 1e9, version.group(1) if version else "?"


def mmpc_ns(n, steps):
    """mmpc on Noh cylindrical at n x n cells: ns per cell per step of `steps` steps after one
    warm-up step, one thread."""
    h = Solver(cases.prepare("noh", {"nx": n, "ny": n, "geometry": "cylindrical"},
                             "grid").scene)
    h.step(h.choose_dt(1e9))  # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        h.step(h.choose_dt(1e9))
    return (time.perf_counter() - t0) / (steps * n * n) * 1e9


def main(argv=None):
    ap = _doc.parser(__doc__, _doc.PERFORMANCE)
    ap.add_argument("sizes", nargs="*", type=int, help="cells per side (default 960 1920)")
    ap.add_argument("--steps", type=int, default=40, help="steps per run (default 40)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each code per size, best "
                    "taken (default 3)")
    ap.add_argument("--source", default=os.environ.get("CLOVERLEAF_SRC"),
                    help="a CloverLeaf_Serial checkout with clover_leaf built (default: "
                         "$CLOVERLEAF_SRC)")
    a = ap.parse_args(argv)
    sizes = a.sizes or ([120, 240] if a.quick else [960, 1920])
    if a.steps < 1 or a.repeat < 1 or any(n < 2 for n in sizes):
        ap.error("--steps and --repeat take at least 1, a size at least 2")
    steps, repeat = a.steps, a.repeat
    try:
        exe, deck_text = find_cloverleaf(a.source)
        why = None
    except NotMeasured as err:
        exe, deck_text, why = None, None, str(err)
    table = _doc.Table("cells", "steps", "CloverLeaf ns/cell/step", "mmpc ns/cell/step",
                       "mmpc / CloverLeaf")
    loads, version, measured = [], "?", 0
    with tempfile.TemporaryDirectory(prefix="mmpc_cloverleaf_") as work:
        for n in sizes:
            loads.append(f"{n}^2 {os.getloadavg()[0]:.1f}")
            best_cl = best_mm = float("inf")
            for _ in range(repeat):
                if why is None:
                    try:
                        ns, version = clover_ns(exe, deck_text, n, steps, work)
                        best_cl = min(best_cl, ns)
                    except NotMeasured as err:
                        why, best_cl = str(err), float("inf")
                best_mm = min(best_mm, mmpc_ns(n, steps))
            if why is None:
                table.row(f"{n}^2", steps, f"{best_cl:.1f}", f"{best_mm:.1f}",
                          f"{best_mm / best_cl:.2f}")
                measured += 1
            else:
                table.row(f"{n}^2", steps, "not measured", f"{best_mm:.1f}", "")
    if measured:
        table.note(f"CloverLeaf {version} (CloverLeaf_Serial{source_version(a.source)}): "
                   f"{compiler_line(exe)}.")
    if why is not None:
        table.note(f"CloverLeaf not measured{' past the rows above' if measured else ''}: "
                   f"{why}.")
    table.note(f"1-minute load average as each size began (this run's own process is part of "
               f"it): {', '.join(loads)}.")
    _doc.publish(a, "cloverleaf",
                 f"CloverLeaf bm_short against mmpc Noh cylindrical (grid), one thread, {steps} "
                 f"steps a run, best of {repeat}, the two alternated run by run; "
                 f"N = {', '.join(map(str, sizes))}", table)


if __name__ == "__main__":
    main()
