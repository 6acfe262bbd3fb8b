"""The seed's figures from one command (`mmpc figures`): runs what is needed, writes PNGs and an
index (Markdown) with mmpc's numbers beside the paper's.

Figures: density rasters of the cross with and without particles (paper Fig. 8); rho(x) of the
steady shock, methods against the exact solution (Fig. 9); rho against radius for all cells of
the blast, a panel per method (Fig. 11), and its 45-degree section (Fig. 12) -- the paper's grid
baseline PPM (remap_order 3) beside MPM, PIC and mmpc's default van Leer grid remap; the shell's
mean gas density against time, methods compared (the 16.03 / 16.49 / ~25 figure); the blast's
peak pressure on particles against the exact Sedov p_s(r0) (docs/verification.md, "Lagrangian
history on particles"); particle counts against time.
`quick` runs everything at low resolution (for tests)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

METHODS = ("grid", "mpm", "pic")
# the paper's grid baseline (EGAK's grid method, PPM, Colella & Woodward 1984): a grid run with
# remap_order 3; "grid" is mmpc's default remap (van Leer). label -> (method, remap_order)
COMPARED = {"ppm": ("grid", 3), "mpm": ("mpm", 2), "pic": ("pic", 2), "grid": ("grid", 2)}


def _run(name, method, out=None, coverage=None, **params):
    """Run a case: its Result, (t, particle count) at every step, its monitor and its module
    (the case's own analysis functions)."""
    from mmpc import cases, run
    case = cases.prepare(name, params, method, coverage)
    counts = []
    mon = case.monitor()
    res = run(case.scene, out, method=case.method, analyse=case.analyse(), monitor=mon,
              case=case.name,
              on_step=lambda h: counts.append((h.state.t, h.part.n if h.part else 0)))
    return res, counts, mon, case.module


def _label(label):
    return {"ppm": "PPM (grid)", "grid": "grid (van Leer)", "mpm": "MPM",
            "pic": "PIC"}[label]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path):
    """Lay out, write atomically (a killed run leaves the old picture or the new one), close."""
    from mmpc.io import atomic_path
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    _plt().close(fig)


def cross(out: Path, quick: bool):
    from .render import render_raster
    n = 30 if quick else 60
    rows, files, counts = [], [], {}
    for method in METHODS:
        d = out / f"run_cross_{method}"
        res, cnt, _, _ = _run("cross", method, d, nx=n, ny=n, outputs=1)
        counts[f"cross {method}"] = cnt
        png = out / f"cross_{method}.png"
        render_raster(d, particles=method != "grid", out=png, size=(500, 500))
        files.append(png.name)
        e = res.summary["errors"]
        rows.append(f"{method}: L1(rho) {e['L1_density']:.4f}, rho in "
                    f"[{e['density_min']:.3f}, {e['density_max']:.3f}]")
    return [("Seed problem 1: density at t = 7.08 (grid, MPM with particles, PIC with "
             "particles); paper Fig. 8: MPM 'exact', grid smeared", files, rows)], counts


def shock1d(out: Path, quick: bool):
    plt = _plt()
    n = 50 if quick else 100
    fig, ax = plt.subplots(figsize=(7, 4))
    rows, counts = [], {}
    xs = None
    for label, style in zip(COMPARED, ("-", "--", ":", "-.")):
        method, order = COMPARED[label]
        res, cnt, _, _ = _run("shock1d", method, nx=n, outputs=1, remap_order=order)
        counts[f"shock1d {label}"] = cnt
        s = res.state
        g = s.geom
        xs = g.xc[g.interior[1]]
        ax.plot(xs, s.rho[g.interior].mean(axis=0), style, label=_label(label))
        e = res.summary["errors"]
        rows.append(f"{_label(label)}: shock at {e['shock_position']:.2f} (exact 40), L1 "
                    f"{e['L1_density']:.3f}, oscillation {e['post_shock_oscillation']:.3f}")
    ax.plot(xs, np.where(xs < 40.0, 2.0, 1.0), "k-", lw=0.8, label="exact")
    ax.set_xlabel("x")
    ax.set_ylabel("density")
    ax.set_title("Seed problem 2, t = 10")
    ax.legend()
    save_figure(fig, out / "shock1d.png")
    return [("Seed problem 2: rho(x) at t = 10, methods against the exact shock (paper Fig. 9: "
             "MPM about the same as PPM, better than PIC)", ["shock1d.png"], rows)], counts


def blast(out: Path, quick: bool):
    plt = _plt()
    n, size = (60, 6.0) if quick else (200, 20.0)
    fig, axes = plt.subplots(1, len(COMPARED), figsize=(4 * len(COMPARED), 3.6), sharey=True)
    rows, counts, sections = [], {}, {}
    for ax, label in zip(axes, COMPARED):
        method, order = COMPARED[label]
        res, cnt, _, mod = _run("blast", method, nx=n, ny=n, size=size, outputs=1,
                                remap_order=order)
        sections[label] = res.state
        t_end = res.state.t
        counts[f"blast {label}"] = cnt
        r, _, rho = mod.radial_cells(res.state)
        sed = mod.exact(res.solver.scene)
        R = sed.shock_radius(res.state.t)
        sel = r < 1.5 * R
        ax.plot(r[sel], rho[sel], ".", ms=1.5)
        rr = np.linspace(1e-3, 1.5 * R, 400)
        ax.plot(rr, sed.profile(rr, res.state.t)[0], "k-", lw=0.8)
        ax.set_title(_label(label))
        ax.set_xlabel("r")
        e = res.summary["errors"]
        rows.append(f"{_label(label)}: shock radius {e['shock_radius']:.3f} (exact "
                    f"{e['shock_radius_exact']:.3f}), half-max spread over angle "
                    f"{100 * e['shock_radius_half_max_spread']:.1f} %, particles max "
                    f"{res.summary['particles']['max']}")
    axes[0].set_ylabel("density")
    save_figure(fig, out / "blast_rho_r.png")
    # the section (paper Fig. 12): cells within 2 degrees of the 45-degree ray
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, style in zip(COMPARED, ("-", "--", ":", "-.")):
        st = sections[label]
        r, th, rho = mod.radial_cells(st)
        sel = np.abs(th - np.pi / 4) < np.radians(2.0)
        o = np.argsort(r[sel])
        ax.plot(r[sel][o], rho[sel][o], style, label=_label(label))
    rr = np.linspace(1e-3, 1.5 * R, 400)
    ax.plot(rr, sed.profile(rr, t_end)[0], "k-", lw=0.8, label="exact")
    ax.set_xlim(0, 1.5 * R)
    ax.set_xlabel("r along the 45-degree section")
    ax.set_ylabel("density")
    ax.legend()
    save_figure(fig, out / "blast_section.png")
    return [("Seed problem 3: rho against radius for all cells at t = 100, a panel per method, "
             "exact Sedov in black (paper Fig. 11: MPM's accuracy close to PPM's, PIC worse)",
             ["blast_rho_r.png"], rows),
            ("Seed problem 3: rho along the 45-degree section (paper Fig. 12)",
             ["blast_section.png"], [])], counts


def shell(out: Path, quick: bool):
    plt = _plt()
    n = 44 if quick else 110
    fig, ax = plt.subplots(figsize=(7, 4))
    rows, counts = [], {}
    paper = {"grid": "16.49 at 0.369", "mpm": "16.03 at 0.368"}
    # as the paper: grid (EGAK) against MPM; PIC is not drawn (with void outside, the cells
    # the shell leaves empty stall its time step)
    for method, style in zip(("grid", "mpm"), ("-", "--")):
        res, cnt, mon, _ = _run("shell", method, nx=n, ny=n, outputs=1)
        counts[f"shell {method}"] = cnt
        t, m = np.array(mon.history).T
        ax.plot(t, m, style, label=method)
        d = res.summary["diagnostics"]
        rows.append(f"{method}: max mean gas density {d['max_mean_gas_density']:.2f} at "
                    f"t = {d['t_max_mean_gas_density']:.3f} (paper: {paper[method]}; 1D ~25)")
    ax.axhline(25.0, color="k", lw=0.6, ls="--", label="1D converged ~25")
    ax.set_xlabel("t")
    ax.set_ylabel("gas mass / gas volume")
    ax.set_title(f"Seed problem 4, {n}x{n}")
    ax.legend()
    save_figure(fig, out / "shell_mean_gas_density.png")
    return [("Seed problem 4: the shell's mean gas density against time, methods compared",
             ["shell_mean_gas_density.png"], rows)], counts


def history(out: Path, quick: bool):
    """Lagrangian history (docs/verification.md, "Lagrangian history on particles"): the blast's
    peak pressure carried by particles against their initial radius,
    with the exact Sedov post-shock pressure, at several resolutions."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    rows = []
    hist = "peak_pressure,peak_cell_pressure,origin_x,origin_y"
    for n, c in zip((30,) if quick else (30, 60, 120), ("C0", "C1", "C2")):
        res, _, _, mod = _run("blast", "mpm", nx=n, ny=n, size=3.0, outputs=1, history=hist)
        pk = mod.peak_pressures(res, lo=0.05, hi=1.0)
        ax.loglog(pk["r0"], pk["peak_pressure"], ".", ms=2, color=c,
                  label=f"particles, {n} cells (dx = {3 / n:.3g})")
        inside = (pk["r0"] > 0.3 * pk["R"]) & (pk["r0"] < 0.9 * pk["R"])
        q = pk["peak_pressure"][inside] / pk["p_s"][inside]
        qc = pk["peak_cell_pressure"][inside] / pk["p_s"][inside]
        rows.append(f"{n} cells: peak / p_s over 0.3-0.9 R, median {np.median(q):.3f} "
                    f"(particles' own state), {np.median(qc):.3f} (grid cells along the "
                    f"path); {inside.sum()} particles")
        R = pk["R"]
    rr = np.geomspace(0.05 * R, R, 200)
    sed = mod.exact(res.solver.scene)
    ax.loglog(rr, sed.post_shock_pressure_at(rr), "k-", lw=1, label="exact p_s(r0)")
    for f in (0.3, 0.9):
        ax.axvline(f * R, color="0.6", lw=0.6, ls=":")
    ax.set_xlabel("initial radius r0")
    ax.set_ylabel("peak pressure")
    ax.set_title("Seed problem 3 with history peak_pressure (t = 100)")
    ax.legend(fontsize=8)
    save_figure(fig, out / "blast_peak_pressure.png")
    return [("Lagrangian history: the peak pressure each particle has seen against its initial "
             "radius, blast on a 3 x 3 box, exact Sedov p_s(r0) = 8E/(25(g+1) alpha r0^3) in "
             "black (dotted: 0.3 and 0.9 R); the captured peak converges to it as dx falls",
             ["blast_peak_pressure.png"], rows)]


def particle_counts(out: Path, counts: dict):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, cnt in counts.items():
        if cnt and max(c for _, c in cnt) > 0 and "grid" not in label:
            t, c = np.array(cnt).T
            ax.plot(t / t[-1], c / max(c[0], 1), label=label)
    ax.set_xlabel("t / t_end")
    ax.set_ylabel("particles / initial")
    ax.legend(fontsize=7)
    save_figure(fig, out / "particle_counts.png")
    return [("Particle counts against time, relative to the initial count (MPM splits and "
             "merges; PIC keeps its count)", ["particle_counts.png"], [])]


def figures(out="figures", quick=False):
    """Run and draw every figure into `out`; return the index path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sections, counts = [], {}
    for fn in (cross, shock1d, blast, shell):
        sec, cnt = fn(out, quick)
        sections += sec
        counts.update(cnt)
    sections += history(out, quick)
    sections += particle_counts(out, counts)
    lines = ["# mmpc: the seed's problems", "",
             f"Regenerate: `mmpc figures --out {out}`" + (" --quick" if quick else ""), ""]
    for caption, files, rows in sections:
        lines += [f"## {caption}", ""]
        lines += [f"![{f}]({f})" for f in files] + [""]
        lines += [f"- {r}" for r in rows] + [""]
    index = out / "index.md"
    index.write_text("\n".join(lines))
    return index
