"""Off-screen pictures of a run's last snapshot: the field's raster drawn by pyvista, framed by
matplotlib (axes in the scene's units, z and r for an r-z run, a colour bar beside the data, a
title naming case, field, method and time, the figure at the picture's aspect), the particles
drawn over it by matplotlib, a window (given, or a crop to where the field departs from the
ambient state); a 1D run is a line plot with the case's exact solution (docs/decisions.md,
"Pictures: ...", "Exact solutions in pictures")."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def _meta(run_dir: Path) -> dict:
    """summary.json (an interrupted run has none yet: {})."""
    try:
        meta = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    return meta if isinstance(meta, dict) else {}


def _title(run_dir: Path, field: str, t: float, meta=None) -> str:
    """case, field, method and time (from summary.json, else the folder's name)."""
    meta = _meta(run_dir) if meta is None else meta
    case = meta.get("case", run_dir.name)
    method = meta.get("method")
    return f"{case}: {field}" + (f" ({method})" if method else "") + f", t = {t:.4g}"


def axis_names(meta: dict):
    """The names of the grid's x and y: an axisymmetric (r-z) run's x is the axis z and its y
    the radius r."""
    return ("z", "r") if meta.get("geometry") == "axisymmetric" else ("x", "y")


def _scalars(values, field):
    """The values and whether to show them on a log scale: a history variable such as
    peak_pressure spans decades (r^-3): the top 4 decades of the positive values."""
    v = np.asarray(values, float)
    pos = v[v > 0]
    if pos.size and pos.max() > 100 * pos.min():
        lo = max(pos.min(), 1e-4 * pos.max())
        return np.maximum(v, lo), True
    return v, False


def exact_line(run_dir, meta=None):
    """The exact solution a run's case provides, as `f(x, t) -> {field: values}` (point values
    along the strip of a 1D run), or None (docs/decisions.md, "Exact solutions in pictures").
    The case is the one the checkpoint records (its script, if unchanged since the run: its
    sha256), its parameters the run's; the case provides `exact_line(p, x, t)`."""
    from mmpc import cases
    from mmpc.io.folder import read_meta
    from mmpc.params import Params
    run_dir = Path(run_dir)
    meta = _meta(run_dir) if meta is None else meta
    try:  # the checkpoint's metadata (a parallel run's: its manifest)
        ck = read_meta(run_dir)[1]
    except Exception:
        ck = {}
    if ck.get("python_scene"):
        return None
    name = meta.get("case", ck.get("case"))
    params = meta.get("params", ck.get("params"))
    script = ck.get("script")
    try:
        if script:
            if not Path(script).is_file() or cases.script_hash(script) != ck.get("script_sha256"):
                return None  # changed or gone: its exact answer may not be this run's
            mod = cases.load_case(script)
        elif isinstance(name, str) and name in cases.list_cases():
            mod = cases.load_case(name)
        else:
            return None
    except Exception:  # a script that no longer loads draws no exact line
        return None
    fn = getattr(mod, "exact_line", None)
    if not callable(fn) or not isinstance(params, dict):
        return None
    p = Params(str(name), params)
    return lambda x, t: fn(p, x, t)


def _check_window(window, bounds, names):
    """The window (x0, x1, y0, y1) as floats inside the domain, or one line naming --window
    and the allowed range."""
    from mmpc.scene import SceneError
    X0, X1, Y0, Y1 = bounds
    a, b = names
    allowed = (f"allowed {a}0 < {a}1 in [{X0:g}, {X1:g}] and {b}0 < {b}1 in [{Y0:g}, {Y1:g}] "
               f"(the domain)")
    try:
        w = tuple(float(v) for v in window)
    except (TypeError, ValueError):
        w = ()
    got = " ".join(str(v) for v in window) if isinstance(window, (list, tuple)) else window
    tol = 1e-9 * max(X1 - X0, Y1 - Y0)
    if (len(w) != 4 or not all(np.isfinite(w)) or not (w[0] < w[1] and w[2] < w[3])
            or w[0] < X0 - tol or w[1] > X1 + tol or w[2] < Y0 - tol or w[3] > Y1 + tol):
        raise SceneError(f"--window: got {got}, {allowed}")
    return (max(w[0], X0), min(w[1], X1), max(w[2], Y0), min(w[3], Y1))


AUTO_CROP_AREA = 0.1   # crop only when the window is under this fraction of the domain
DEPARTED = 1e-3        # departed: |v - ambient| above this fraction of the largest departure


def auto_window(xe, ye, values):
    """The window to which a default picture crops (docs/decisions.md, "Pictures: the window"):
    the cells where the field departs from the ambient state (the median of the border cells,
    which most of them must hold) by more than DEPARTED of its largest departure, plus a margin
    of 15 % of their extent and at least 2 cells; None (the whole domain) if that window is not
    under AUTO_CROP_AREA of the domain. xe, ye: cell edges; values (ny, nx)."""
    v = np.asarray(values, float)
    if v.ndim != 2 or min(v.shape) < 2 or not np.isfinite(v).all():
        return None
    ring = np.concatenate([v[0], v[-1], v[1:-1, 0], v[1:-1, -1]])
    amb = float(np.median(ring))
    dev = np.abs(v - amb)
    big = float(dev.max())
    if big == 0.0:
        return None
    departed = dev > DEPARTED * big
    if (np.abs(ring - amb) > DEPARTED * big).mean() > 0.5:  # the border holds no one state
        return None
    jj, ii = np.nonzero(departed)
    bx0, bx1 = xe[ii.min()], xe[ii.max() + 1]
    by0, by1 = ye[jj.min()], ye[jj.max() + 1]
    cell = max(np.diff(xe).max(), np.diff(ye).max())
    m = max(0.15 * max(bx1 - bx0, by1 - by0), 2.0 * cell)
    w = (max(bx0 - m, xe[0]), min(bx1 + m, xe[-1]), max(by0 - m, ye[0]), min(by1 + m, ye[-1]))
    if (w[1] - w[0]) * (w[3] - w[2]) > AUTO_CROP_AREA * (xe[-1] - xe[0]) * (ye[-1] - ye[0]):
        return None
    return w, amb


def thin(x, y, block, offset=0.0):
    """Indices (ascending) of at most one particle per block x block square (the first one in
    it), the squares starting `offset` before the smallest coordinates: more particles than
    the picture's pixels can tell apart are drawn as one per square."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return np.zeros(0, np.int64)
    i = np.floor((x - x.min() + offset) / block).astype(np.int64)
    j = np.floor((y - y.min() + offset) / block).astype(np.int64)
    _, idx = np.unique(i * (j.max() + 1) + j, return_index=True)
    return np.sort(idx)


def render_raster(run_dir, field="density", particles=False, out=None, size=(800, 800),
                  cmap="viridis", window="auto"):
    """Render `field` of the last snapshot in run_dir to a PNG that fits in `size` pixels
    (the figure follows the window's aspect); return its path. A field of the particles (a
    history variable such as peak_pressure) colours the particles over the grid's density in
    grey. window: (x0, x1, y0, y1) in the scene's units, "auto" (crop to where the field
    departs from the ambient state when that is a small part of the domain; the title says
    so) or None (the whole domain). A 1D run is a line plot, with the case's exact solution
    when it provides one."""
    from mmpc.scene import SceneError
    from .export import run_series, _particle_files
    run_dir = Path(run_dir)
    series = run_series(run_dir)
    t, last = series[-1]
    out = _out_path(out, run_dir, field)
    import pyvista as pv
    from mmpc.io.vtk import quiet_vtk
    pv.OFF_SCREEN = True
    pfile = dict(_particle_files(run_dir, series)).get(t)
    with quiet_vtk():
        mesh = pv.read(last) if last.is_file() else None
        pts = pv.read(pfile) if pfile is not None and Path(pfile).is_file() else None
    if mesh is None or mesh.n_cells == 0:
        raise SceneError(f"snapshot {last} is missing or reads back empty (damaged?)")
    if particles and pts is None:
        raise SceneError(f"--particles: the run in {run_dir} has no particles")
    on_particles = field not in mesh.cell_data
    if on_particles and not (particles and field in pts.point_data):
        allowed = list(mesh.cell_data.keys())
        if pts is not None:
            allowed += [f"{k} (with --particles)" for k in pts.point_data.keys()]
        raise SceneError(f"--field: {field!r} is not in the snapshot, allowed one of "
                         f"{', '.join(allowed)}")
    meta = _meta(run_dir)
    names = axis_names(meta)
    bounds = tuple(mesh.bounds[:4])
    explicit = window is not None and not (isinstance(window, str) and window == "auto")
    if explicit:
        window = _check_window(window, bounds, names)
    dims = mesh.dimensions
    ncell = sorted((dims[0] - 1, dims[1] - 1))
    title = _title(run_dir, field, t, meta)
    if ncell[0] <= 4 and ncell[1] > 4 * ncell[0]:  # a 1D problem: a strip a few cells wide
        return _line_plot(mesh, pts if particles else None, field, on_particles, title, out,
                          size, names, exact_line(run_dir, meta), t,
                          window if explicit else None)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    crop_note = ""
    if window == "auto":
        window = None
        shown = "density" if on_particles else field
        if isinstance(mesh, pv.RectilinearGrid):
            nx, ny = len(mesh.x) - 1, len(mesh.y) - 1
            found = auto_window(np.asarray(mesh.x), np.asarray(mesh.y),
                                np.asarray(mesh.cell_data[shown], float).reshape(ny, nx))
            if found is not None:
                window, amb = found
                crop_note = (f"\ncropped to where {shown} departs from {amb:.4g}; "
                             f"--window {' '.join(f'{b:g}' for b in bounds)} shows all")
    x0, x1, y0, y1 = window if window is not None else bounds
    if window is not None and not crop_note:
        crop_note = (f"\n{names[0]} in [{x0:.4g}, {x1:.4g}], {names[1]} in [{y0:.4g}, "
                     f"{y1:.4g}]")

    # the data's raster at the window's aspect: parallel projection filling the window exactly
    W = 1000
    H = max(50, int(round(W * (y1 - y0) / max(x1 - x0, 1e-300))))
    if H > 1000:
        W, H = max(50, int(round(1000 * (x1 - x0) / (y1 - y0)))), 1000
    pl = pv.Plotter(off_screen=True, window_size=[W, H])
    if on_particles:
        pl.add_mesh(mesh, scalars="density", preference="cell", cmap="Greys",
                    show_scalar_bar=False)
        vals, log = _scalars(pts[field], field)
        lo, hi = float(vals.min()), float(vals.max())
    else:
        vals, log = np.asarray(mesh.cell_data[field], float), False
        inside = _cells_in(mesh, (x0, x1, y0, y1))
        shown = vals[inside] if inside.any() else vals
        lo, hi = float(shown.min()), float(shown.max())
        pl.add_mesh(mesh, scalars=field, preference="cell", cmap=cmap, clim=(lo, hi),
                    show_scalar_bar=False)
    pl.view_xy()
    cam = pl.camera
    cam.parallel_projection = True
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    cam.focal_point = (cx, cy, 0.0)
    cam.position = (cx, cy, 1.0 + max(bounds[1] - bounds[0], bounds[3] - bounds[2]))
    cam.up = (0.0, 1.0, 0.0)
    cam.parallel_scale = 0.5 * (y1 - y0)
    img = pl.screenshot(return_img=True)
    pl.close()

    dpi = 100
    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    ax = fig.add_subplot()
    ax.imshow(img, extent=(x0, x1, y0, y1), origin="upper", interpolation="nearest")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(title + crop_note, fontsize=10)
    from mpl_toolkits.axes_grid1 import make_axes_locatable
    cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.15)
    norm = LogNorm(lo, hi) if log and lo > 0 else Normalize(lo, hi if hi > lo else lo + 1)
    cb = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax)
    cb.set_label(field + (" (log)" if log else ""))
    _fit_figure(fig, size, dpi)
    if particles and pts.n_points:
        if on_particles:
            colours = vals
        elif field in pts.point_data:
            colours = np.asarray(pts[field], float)
        else:
            colours = None
        _draw_particles(ax, pts, colours, on_particles, norm, cmap, (x0, x1, y0, y1), dpi)
    _save(fig, out, dpi)
    plt.close(fig)
    return out


TILE_PX, DOT_PX = 2, 6  # the pixels a particle needs, drawn as a tile or as a dot


def _draw_particles(ax, pts, colours, tiles, norm, cmap, window, dpi):
    """The particles in the window (docs/decisions.md, "Pictures: particles").

    tiles (a field of the particles): each particle is its box (box_width_x x box_width_y
    about it), at least TILE_PX pixels, coloured by its value; dots (over a cell field): a
    third of the particles' spacing (2 to 8 pixels), coloured by the particle's own value of
    the field (by material when it has none), rimmed black on light colours and white on dark
    ones. More particles than one per TILE_PX^2 (DOT_PX^2) pixels are thinned to one per
    square a whole number of their spacing wide, the squares centred on the lattice the
    particles start on (no moire on an undisturbed lattice)."""
    import matplotlib
    from matplotlib.collections import PolyCollection
    x0, x1, y0, y1 = window
    xy = np.asarray(pts.points)[:, :2]
    sel = np.nonzero((xy[:, 0] >= x0) & (xy[:, 0] <= x1)
                     & (xy[:, 1] >= y0) & (xy[:, 1] <= y1))[0]
    if sel.size == 0:
        return None
    box = ax.get_window_extent()
    ppu = box.width / (x1 - x0)  # pixels per unit (equal aspect)
    if "box_width_x" in pts.point_data and "box_width_y" in pts.point_data:
        bw = np.stack([np.asarray(pts["box_width_x"], float),
                       np.asarray(pts["box_width_y"], float)], axis=1)
    else:
        bw = np.full((len(xy), 2), np.sqrt((x1 - x0) * (y1 - y0) / sel.size))
    spacing = float(np.median(np.sqrt(bw[sel, 0] * bw[sel, 1])))
    if not spacing > 0:
        spacing = float(np.sqrt((x1 - x0) * (y1 - y0) / sel.size))
    least = TILE_PX if tiles else DOT_PX
    keep, block = sel, spacing
    if sel.size > box.width * box.height / least ** 2:
        block = spacing * np.ceil(least / (spacing * ppu))
        keep = sel[thin(xy[sel, 0], xy[sel, 1], block, offset=0.5 * spacing)]
    if colours is not None:
        c = np.asarray(colours, float)[keep]
        rgba = matplotlib.colormaps[cmap](norm(c))
    else:
        c = np.asarray(pts["material"], float)[keep] if "material" in pts.point_data \
            else np.zeros(keep.size)
        rgba = matplotlib.colormaps["tab10"](c.astype(int) % 10)
    if tiles:
        w = np.maximum(bw[keep], max(block if keep.size < sel.size else 0.0, least / ppu))
        cx, cy = xy[keep, 0], xy[keep, 1]
        hx, hy = 0.5 * w[:, 0], 0.5 * w[:, 1]
        verts = np.stack([np.stack([cx - hx, cy - hy], 1), np.stack([cx + hx, cy - hy], 1),
                          np.stack([cx + hx, cy + hy], 1), np.stack([cx - hx, cy + hy], 1)],
                         axis=1)
        coll = PolyCollection(verts, facecolors=rgba, edgecolors="none", linewidths=0,
                              antialiased=False, label="particles")
        ax.add_collection(coll)
        return coll
    d = float(np.clip(block * ppu / 3.0, 2.0, 8.0))  # pixels
    lum = rgba[:, :3] @ np.array([0.299, 0.587, 0.114])
    rim = np.where(lum[:, None] > 0.5, [[0.0, 0.0, 0.0, 1.0]], [[1.0, 1.0, 1.0, 1.0]])
    pt = 72.0 / dpi  # points per pixel
    return ax.scatter(xy[keep, 0], xy[keep, 1], s=(d * pt) ** 2, c=rgba, marker="o",
                      linewidths=0.5 * pt, edgecolors=rim, label="particles")


def _cells_in(mesh, window):
    """A mask of the cells whose centres are in the window (the colour scale is theirs)."""
    c = np.asarray(mesh.cell_centers().points)
    x0, x1, y0, y1 = window
    return (c[:, 0] >= x0) & (c[:, 0] <= x1) & (c[:, 1] >= y0) & (c[:, 1] <= y1)


def _fit_figure(fig, size, dpi, min_px=150):
    """Lay the figure out, then shrink the dimension the equal-aspect picture leaves partly
    empty, so the figure follows the window's aspect within `size`."""
    fig.tight_layout()
    for _ in range(2):
        fig.canvas.draw()
        tb = fig.get_tightbbox(fig.canvas.get_renderer())
        w, h = fig.get_size_inches()
        ex_w, ex_h = w - tb.width, h - tb.height
        if abs(ex_w - ex_h) * dpi < 2:
            break
        if ex_w > ex_h:
            w = max(min_px / dpi, w - (ex_w - ex_h))
        else:
            h = max(min_px / dpi, h - (ex_h - ex_w))
        fig.set_size_inches(w, h)
        fig.tight_layout()


def _out_path(out, run_dir, field) -> Path:
    """The PNG to write: --out, or FIELD.png in a folder --out names (the run folder by
    default), ".png" added to a name without a suffix; one line if it cannot be written
    there (no such folder, read-only, not a file system that takes files)."""
    import os
    from mmpc.scene import SceneError
    out = Path(out) if out else Path(run_dir)
    if out.is_dir():
        out = out / f"{field}.png"
    elif not out.suffix:
        out = out.with_name(out.name + ".png")
    if not out.parent.is_dir():
        raise SceneError(f"--out: no such folder {out.parent}")
    if out.exists() and not out.is_file():
        raise SceneError(f"--out: {out} is not a file")
    probe = out.with_name(f".{out.stem}.probe{os.getpid()}.png")
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise SceneError(f"--out: cannot write into {out.parent} ({e.strerror})") from None
    return out


def _save(fig, out, dpi):
    from mmpc.scene import SceneError
    try:
        fig.savefig(out, dpi=dpi)
    except OSError as e:  # the folder went, the disk filled
        raise SceneError(f"--out: cannot write {out} ({e.strerror})") from None


def _line_plot(mesh, pts, field, on_particles, title, out, size, names=("x", "y"),
               exact=None, t=None, window=None):
    """A 1D run: the field along the grid's long direction, the particles' values as dots,
    the case's exact solution (exact(x, t) -> {field: values}) as a black line when it has
    this field; window: its range along the strip is the plot's."""
    import sys
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dims = mesh.dimensions
    axis = 0 if dims[0] >= dims[1] else 1
    centres = np.asarray(mesh.cell_centers().points)[:, axis]
    lo, hi = mesh.bounds[2 * axis], mesh.bounds[2 * axis + 1]
    if window is not None:
        lo, hi = window[2 * axis], window[2 * axis + 1]
    dpi = 100
    fig, ax = plt.subplots(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    if not on_particles:
        order = np.argsort(centres)
        ax.plot(centres[order], np.asarray(mesh.cell_data[field])[order], "-", lw=1.2,
                label="cells")
    if pts is not None and pts.n_points and field in pts.point_data:
        ax.plot(np.asarray(pts.points)[:, axis], np.asarray(pts[field]), ".", ms=2,
                label="particles")
    if exact is not None:
        x = np.linspace(lo, hi, 2001)
        try:
            ex = exact(x, t)
            y = None if not isinstance(ex, dict) or field not in ex else \
                np.broadcast_to(np.asarray(ex[field], float), x.shape)
        except Exception as e:  # the case's function: the picture is drawn without it
            sys.stderr.write(f"mmpc: render: the case's exact_line failed ({type(e).__name__}: "
                             f"{e}); drawn without the exact solution\n")
            y = None
        if y is not None:
            ax.plot(x, y, "k-", lw=0.9, label="exact", zorder=1.5)
    if len(ax.get_lines()) > 1:
        ax.legend()
    ax.set_xlim(lo, hi)
    ax.set_xlabel(names[axis])
    ax.set_ylabel(field)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    _save(fig, out, dpi)
    plt.close(fig)
    return out
