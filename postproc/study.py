"""`mmpc study`: what accuracy costs in time. A matrix of methods x resolutions (x particles per
cell) on problems with exact answers; per run the error, wall time, steps, particle count and
peak memory; a CSV, a log-log plot of error against wall time per problem (Pareto front marked),
and a Markdown table with the fitted convergence order and the time to reach a target error."""
from __future__ import annotations

import csv
import time
import tracemalloc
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
PROBLEMS = {
    "cross": ("L1_density", (0.05, 0.01), ["grid-donor", "grid-2nd", "grid-ppm", "pic", "mpm-all",
                                           "mpm-band"],
              ([15, 30, 60, 120], [30, 60, 120, 240]), {}, [1, 4, 9]),
    "sod": ("L1_density", 0.003, ["grid-donor", "grid-2nd", "grid-ppm", "lagrangian"],
            ([50, 100, 200, 400], [100, 200, 400, 800]), {}, [None]),
    "shock1d": ("L1_density", 0.5, ["grid-donor", "grid-2nd", "grid-ppm", "pic", "mpm-all"],
                ([25, 50, 100, 200], [50, 100, 200, 400]), {}, [4]),
    "blast": ("shock_radius_rel_error", 0.01,
              ["grid-2nd", "grid-ppm", "pic", "mpm-all", "mpm-band"],
              ([20, 40, 80, 160], [50, 100, 200, 400]), {"size": 5.0, "t_end": 20.0}, [1]),
}
# the rotating disc (one revolution) at three Courant numbers: "vortex@cfl" runs case vortex
for _cfl in (0.5, 0.25, 0.1):
    PROBLEMS[f"vortex@{_cfl}"] = ("E_vf", 0.05, ["grid-2nd", "pic", "mpm-all"],
                                  ([16, 32], [25, 50, 100]), {"cfl": _cfl}, [4])
FIELDS = ["problem", "method", "nx", "ny", "ppc", "error", "wall_s", "steps", "particles_max",
          "peak_mem_mb", "error_name", "other_errors"]
# further norms recorded per problem (interface width as the volume-fraction L1, shock position)
OTHER = {"cross": ("L1_vf",), "sod": (), "shock1d": ("shock_position",),
         "blast": ("L1_density_radial", "shock_radius_half_max_spread"),
         "vortex": ("centroid_lag",)}


def one(problem, label, n, ppc, fixed):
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
    tracemalloc.start()
    t0 = time.perf_counter()
    r = run(c.scene, method=c.method, analyse=c.analyse())
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    key = PROBLEMS[problem][0]
    s = r.summary
    return {"problem": problem, "method": label, "nx": s["nx"], "ny": s["ny"],
            "ppc": ppc if method != "grid" else "", "error": abs(s["errors"][key]),
            "wall_s": wall, "steps": s["steps"], "particles_max": s["particles"]["max"],
            "peak_mem_mb": round(peak, 1), "error_name": key,
            "other_errors": ";".join(f"{k}={s['errors'][k]:.6g}" for k in OTHER[case])}


def order_of(rows):
    """Slope of -log(error) against log(nx) (error ~ nx^-p)."""
    n = np.array([r["nx"] for r in rows], float)
    e = np.array([r["error"] for r in rows], float)
    ok = e > 0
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
    best, front = np.inf, []
    for r in sorted(rows, key=lambda r: r["wall_s"]):
        if r["error"] < best:
            best = r["error"]
            front.append(r)
    return front


def study(out="study", quick=False, problems=None, progress=print):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for problem, (key, target, methods, res, fixed, ppcs) in PROBLEMS.items():
        if problems and problem not in problems:
            continue
        for label in methods:
            for ppc in (ppcs if METHODS[label][0] != "grid" else [None]):
                for n in res[0 if quick else 1]:
                    row = one(problem, label, n, ppc, fixed)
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


def plot(rows, out):
    from .figures import _plt, save_figure
    plt = _plt()
    probs = [p for p in PROBLEMS if any(r["problem"] == p for r in rows)]
    fig, axes = plt.subplots(1, len(probs), figsize=(5 * len(probs), 4), squeeze=False)
    for ax, p in zip(axes[0], probs):
        for lab, rs in _curves(rows, p).items():
            rs = sorted(rs, key=lambda r: r["nx"])
            ax.loglog([r["wall_s"] for r in rs], [r["error"] for r in rs], "o-", label=lab,
                      ms=4)
            for r in rs:
                ax.annotate(str(r["nx"]), (r["wall_s"], r["error"]), fontsize=6)
        front = pareto([r for r in rows if r["problem"] == p])
        ax.loglog([r["wall_s"] for r in front], [r["error"] for r in front], "k--", lw=0.8,
                  label="Pareto front")
        ax.set_title(f"{p} ({PROBLEMS[p][0]})")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("error")
        ax.legend(fontsize=6)
    save_figure(fig, out / "error_vs_time.png")


def table(rows, out):
    lines = ["# Accuracy against time", "",
             "| problem | method | order | time to target [s] | best error | its wall [s] |",
             "|---|---|---|---|---|---|"]
    for p, (key, targets, *_) in PROBLEMS.items():
        curves = _curves(rows, p)
        if not curves:
            continue
        for target in (targets if isinstance(targets, tuple) else (targets,)):
            times = {}
            for lab, rs in curves.items():
                rs = sorted(rs, key=lambda r: r["nx"])
                tt = time_to(rs, target)
                times[lab] = tt
                best = min(rs, key=lambda r: r["error"])
                lines.append(f"| {p} ({key} = {target}) | {lab} | {order_of(rs):.2f} | "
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
