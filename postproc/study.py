"""`mmpc study`: what accuracy costs in time. A matrix of methods x resolutions (x particles per
cell) on problems with exact answers; per run the error, wall time, steps, particle count and
peak memory; a CSV, a grid of log-log panels of error against wall time (one per problem, the
Pareto front and the methods on it named, errors at round-off drawn on a floor), and a Markdown
table with the fitted convergence order and the time to reach a target error."""
from __future__ import annotations

import csv
import multiprocessing
import resource
import time
from pathlib import Path

import numpy as np

# method label -> (method, coverage, remap_order)
# (grid-ppm: the paper's grid baseline, PPM after Colella & Woodward 1984, docs/method.md)
METHODS = {"grid-donor": ("grid", None, 1), "grid-2nd": ("grid", None, 2),
           "grid-ppm": ("grid", None, 3),
           "pic": ("pic", "all", 2), "mpm-all": ("mpm", "all", 2), "mpm-band": ("mpm", "band", 2),
           # a pure Lagrangian run (no remap; the mesh moves with the flow)
           "lagrangian": ("grid", None, 2)}

# problem -> (error key, target error, methods, resolutions (quick, full), fixed params, ppcs)
# The cross's edges fall on cell faces only where nx is a multiple of 60 (its edges are
# multiples of 0.2 in a box of 12): every resolution here cuts cells, so a method's error
# there is its own, not the alignment's.
PROBLEMS = {
    "cross": ("L1_density", (0.05, 0.01), ["grid-donor", "grid-2nd", "grid-ppm", "pic", "mpm-all",
                                           "mpm-band"],
              ([25, 35, 50, 70], [35, 50, 70, 100, 140]), {}, [1, 4, 9]),
    "sod": ("L1_density", 0.003, ["grid-donor", "grid-2nd", "grid-ppm", "lagrangian"],
            ([50, 100, 200, 400], [100, 200, 400, 800]), {}, [None]),
    "shock1d": ("L1_density", 0.5, ["grid-donor", "grid-2nd", "grid-ppm", "pic", "mpm-all"],
                ([25, 50, 100, 200], [50, 100, 200, 400]), {}, [4]),
    "blast": ("shock_radius_rel_error", 0.01,
              ["grid-2nd", "grid-ppm", "pic", "mpm-all", "mpm-band"],
              ([20, 40, 80, 160], [50, 100, 200]), {"size": 5.0, "t_end": 20.0}, [1]),
}
# the rotating disc (one revolution) at three Courant numbers: "vortex@cfl" runs case vortex
for _cfl in (0.5, 0.25, 0.1):
    PROBLEMS[f"vortex@{_cfl}"] = ("E_vf", (0.01, 0.005), ["grid-2nd", "grid-ppm", "pic", "mpm-all"],
                                  ([16, 32], [25, 50, 100]), {"cfl": _cfl}, [4])
FIELDS = ["problem", "method", "nx", "ny", "ppc", "error", "wall_s", "steps", "particles_max",
          "peak_mem_mb", "error_name", "other_errors"]
# further norms recorded per problem (interface width as the volume-fraction L1, shock position)
OTHER = {"cross": ("L1_vf",), "sod": (), "shock1d": ("shock_position",),
         "blast": ("L1_density_radial", "shock_radius_half_max_spread"),
         "vortex": ("centroid_lag",)}
# an error below this is round-off (the cross under MPM: ~1e-13, tests/test_transport.py):
# the panels draw it on this floor and the fitted order leaves it out
ROUND_OFF = 1e-9


def shown(row):
    """A run's error as the panels and the front take it: round-off on the floor."""
    return max(row["error"], ROUND_OFF)


def one(problem, label, n, ppc, fixed):
    """One run of the study: its row (error, wall time of the run, steps, particles)."""
    from mmpc import cases, run
    method, coverage, order = METHODS[label]
    case = problem.split("@")[0]
    declared = cases.prepare(case).params  # the case's parameters at their defaults
    params = dict(fixed)
    if "nx" in declared:
        params["nx"] = n
    if case in ("cross", "blast", "vortex"):
        params["ny"] = n
    if problem == "shock1d":  # square cells: 50 x 4 box (a fixed 4-row strip at nx = 400 has
        params["ny"] = max(1, round(0.08 * n))  # dx/dy = 1/8, and its L1 stops converging)
    if "remap_order" in declared:
        params["remap_order"] = order
    if ppc is not None and "ppc" in declared and method != "grid":
        params["ppc"] = ppc
    if "outputs" in declared:
        params["outputs"] = 1
    if label == "lagrangian":
        params["remap"] = False
    c = cases.prepare(case, params, method, coverage if method != "grid" else None)
    t0 = time.perf_counter()
    r = run(c.scene, method=c.method, analyse=c.analyse())
    wall = time.perf_counter() - t0
    key = PROBLEMS[problem][0]
    s = r.summary
    return {"problem": problem, "method": label, "nx": s["nx"], "ny": s["ny"],
            "ppc": ppc if method != "grid" else "", "error": abs(s["errors"][key]),
            "wall_s": wall, "steps": s["steps"], "particles_max": s["particles"]["max"],
            "peak_mem_mb": 0.0, "error_name": key,
            "other_errors": ";".join(f"{k}={s['errors'][k]:.6g}" for k in OTHER[case])}


def _resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2 ** 20


def _child(conn, fn, args):
    try:
        base = _resident_mb()
        out = fn(*args)
        # the call's own memory: the process's peak resident set above what it held at the
        # fork (the interpreter and the imports it shares with the study)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - base
        conn.send((out, max(peak, 0.0)))
    except BaseException as exc:  # the parent names the run and re-raises
        conn.send(exc)
    finally:
        conn.close()


def in_process(fn, *args):
    """fn(*args) in a process of its own (forked): (its result, its peak memory in MB above
    the fork's). Each run's memory is then its own, and no run is timed under a memory
    tracer (tracemalloc slowed a particle run two to three times)."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn, args))
    proc.start()
    send.close()
    try:
        out = recv.recv()
    except EOFError:
        out = RuntimeError(f"the process died (exit status {proc.exitcode})")
    proc.join()
    if isinstance(out, BaseException):
        raise RuntimeError(f"{getattr(fn, '__name__', fn)}{args}: {out}") from out
    return out


def measured(problem, label, n, ppc, fixed):
    """one() in a process of its own, its row with the run's peak memory."""
    row, peak = in_process(one, problem, label, n, ppc, fixed)
    row["peak_mem_mb"] = round(peak, 1)
    return row


def order_of(rows):
    """Slope of -log(error) against log(nx) (error ~ nx^-p)."""
    n = np.array([r["nx"] for r in rows], float)
    e = np.array([r["error"] for r in rows], float)
    ok = e > ROUND_OFF  # round-off has no order
    if ok.sum() < 2:
        return float("nan")
    return float(-np.polyfit(np.log(n[ok]), np.log(e[ok]), 1)[0])


def time_to(rows, target):
    """Wall time at which the error reaches `target` (log-log interpolation), or nan."""
    rows = sorted(rows, key=lambda r: r["wall_s"])
    for a, b in zip(rows, rows[1:]):
        if a["error"] >= target >= b["error"] > 0:
            f = np.log(target / a["error"]) / np.log(b["error"] / a["error"])
            return float(np.exp(np.log(a["wall_s"]) + f * np.log(b["wall_s"] / a["wall_s"])))
    if rows and rows[0]["error"] <= target:
        return rows[0]["wall_s"]
    return float("nan")


def pareto(rows):
    """The runs no faster run beats (errors at round-off count as equal: the floor)."""
    best, front = np.inf, []
    for r in sorted(rows, key=lambda r: r["wall_s"]):
        if shown(r) < best:
            best = shown(r)
            front.append(r)
    return front


def preload():
    """Import in the study's own process what a run imports on first use (the exact solutions'
    scipy: 0.7 s at the first sod run), so that no forked run counts it in its wall time."""
    import scipy.integrate  # noqa: F401 (Sedov's solution)
    import scipy.optimize  # noqa: F401 (the Riemann solutions)

    import mmpc.exact.riemann  # noqa: F401
    import mmpc.exact.sedov  # noqa: F401
    import mmpc.runner  # noqa: F401


def study(out="study", quick=False, problems=None, progress=print):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    preload()
    rows = []
    for problem, (key, target, methods, res, fixed, ppcs) in PROBLEMS.items():
        if problems and problem not in problems:
            continue
        for label in methods:
            for ppc in (ppcs if METHODS[label][0] != "grid" else [None]):
                for n in res[0 if quick else 1]:
                    row = measured(problem, label, n, ppc, fixed)
                    rows.append(row)
                    if progress:
                        progress(f"{problem:8s} {label:10s} ppc={row['ppc'] or '-':<2} "
                                 f"n={n:<4} error={row['error']:.3e} wall={row['wall_s']:.2f}s")
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    plot(rows, out)
    table(rows, out)
    return out


def _curves(rows, problem):
    out = {}
    for r in rows:
        if r["problem"] == problem:
            lab = r["method"] + (f" ppc={r['ppc']}" if r["ppc"] else "")
            out.setdefault(lab, []).append(r)
    return out


# colour by method, line and marker by particles per cell (the same in every panel)
COLOURS = {"grid-donor": "tab:gray", "grid-2nd": "tab:blue", "grid-ppm": "tab:cyan",
           "lagrangian": "tab:olive", "pic": "tab:orange", "mpm-all": "tab:red",
           "mpm-band": "tab:purple"}
PPC_STYLE = {"": ("-", "o"), "1": (":", "s"), "4": ("-", "o"), "9": ("--", "^")}


def front_labels(rows):
    """The curves on the Pareto front of a problem's rows, fastest first (each once)."""
    labels = []
    for r in pareto(rows):
        lab = r["method"] + (f" ppc={r['ppc']}" if r["ppc"] else "")
        if lab not in labels:
            labels.append(lab)
    return labels


def plot(rows, out):
    """A grid of panels, one a problem: error against wall time per curve, the Pareto front
    dashed and its curves named, an error below ROUND_OFF on the floor (open triangle)."""
    from .figures import _plt, save_figure
    plt = _plt()
    from matplotlib.ticker import NullFormatter
    probs = [p for p in PROBLEMS if any(r["problem"] == p for r in rows)]
    ncol = min(4, len(probs) + 1)
    nrow = -(-(len(probs) + 1) // ncol)  # one more panel: the legend
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 4.0 * nrow), squeeze=False)
    handles = {}
    for ax, p in zip(axes.flat, probs):
        prow = [r for r in rows if r["problem"] == p]
        floored = False
        for lab, rs in _curves(rows, p).items():
            rs = sorted(rs, key=lambda r: r["nx"])
            ls, mk = PPC_STYLE.get(str(rs[0]["ppc"]), ("-", "o"))
            colour = COLOURS.get(rs[0]["method"], "k")
            t = [r["wall_s"] for r in rs]
            e = [shown(r) for r in rs]
            h, = ax.loglog(t, e, ls=ls, marker=mk, color=colour, ms=4, lw=1.2, label=lab)
            handles[lab] = h
            low = [(ti, ei) for ti, ei, r in zip(t, e, rs) if r["error"] < ROUND_OFF]
            if low:
                floored = True
                ax.loglog(*zip(*low), "v", mfc="white", color=colour, ms=7)
        if floored:
            ax.axhline(ROUND_OFF, color="0.6", lw=0.8, ls=":")
            ax.text(0.02, ROUND_OFF * 1.6, f"round-off (< {ROUND_OFF:.0e})", fontsize=7,
                    color="0.4", transform=ax.get_yaxis_transform())
        front = pareto(prow)
        ax.loglog([r["wall_s"] for r in front], [shown(r) for r in front], "k--", lw=0.8)
        for r in front:
            ax.annotate(str(r["nx"]), (r["wall_s"], shown(r)), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
        ax.set_title(f"{p}: {PROBLEMS[p][0]}\nfront: " + ", ".join(front_labels(prow)),
                     fontsize=9)
        for axis in (ax.xaxis, ax.yaxis):  # decades only: minor labels overlap on short axes
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("wall time [s]", fontsize=8)
        ax.set_ylabel("error", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
    rest = list(axes.flat)[len(probs):]
    for ax in rest:
        ax.axis("off")
    if rest:
        from matplotlib.lines import Line2D
        extra = [Line2D([], [], color="k", ls="--", lw=0.8, label="Pareto front (labels: cells "
                        "per side)"),
                 Line2D([], [], color="0.3", marker="v", mfc="white", ls="", label="at round-off")]
        rest[0].legend(handles=list(handles.values()) + extra, loc="center", fontsize=8,
                       frameon=False)
    save_figure(fig, out / "error_vs_time.png")


def table(rows, out):
    minutes = sum(r["wall_s"] for r in rows) / 60
    lines = ["# Accuracy against time", "",
             f"{len(rows)} runs, {minutes:.0f} minutes of runs in all (their wall times summed).",
             "",
             "| problem | method | order | time to target [s] | best error | its wall [s] |",
             "|---|---|---|---|---|---|"]
    for p, (key, targets, *_) in PROBLEMS.items():
        curves = _curves(rows, p)
        if not curves:
            continue
        front = ", ".join(front_labels([r for r in rows if r["problem"] == p]))
        lines.append(f"| {p} | Pareto front: {front} | | | | |")
        for target in (targets if isinstance(targets, tuple) else (targets,)):
            times = {}
            for lab, rs in curves.items():
                rs = sorted(rs, key=lambda r: r["nx"])
                tt = time_to(rs, target)
                times[lab] = tt
                best = min(rs, key=lambda r: r["error"])
                order = ("round-off" if all(r["error"] < ROUND_OFF for r in rs)
                         else f"{order_of(rs):.2f}")
                lines.append(f"| {p} ({key} = {target}) | {lab} | {order} | "
                             f"{tt:.3g} | {best['error']:.3e} | {best['wall_s']:.3g} |")
            ok = {k: v for k, v in times.items() if np.isfinite(v)}
            if ok:
                cheapest = min(ok, key=ok.get)
                others = ", ".join(f"{k} {v / ok[cheapest]:.1f}x" for k, v in ok.items()
                                   if k != cheapest)
                lines.append(f"| {p} | cheapest to {key} = {target}: **{cheapest}** | | "
                             f"{ok[cheapest]:.3g} | {others or '(no other reaches it)'} | |")
    (out / "table.md").write_text("\n".join(lines) + "\n")


def redraw(out):
    """Plot and table again from an existing runs.csv (no runs)."""
    out = Path(out)
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("error", "wall_s"):
            r[k] = float(r[k])
        for k in ("nx", "ny", "steps", "particles_max"):
            r[k] = int(r[k])
    plot(rows, out)
    table(rows, out)
