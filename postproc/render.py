"""Off-screen density rasters of a run's last snapshot (pyvista), optionally particles on top."""
from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def render_raster(run_dir, field="density", particles=False, out=None, size=(800, 800),
                  cmap="viridis"):
    """Render `field` of the last snapshot in run_dir to a PNG; return its path. A field of
    the particles (a history variable such as peak_pressure) colours the particles over the
    grid's density in grey."""
    import pyvista as pv
    from mmpc.io import read_series

    pv.OFF_SCREEN = True
    run_dir = Path(run_dir)
    series = read_series(run_dir)
    t, last = series[-1]
    mesh = pv.read(last)
    pfile = last.with_name(last.name.replace("grid_", "particles_")).with_suffix(".vtp")
    pts = pv.read(pfile) if pfile.exists() else None
    on_particles = field not in mesh.cell_data
    if on_particles and not (particles and pts is not None and field in pts.point_data):
        from mmpc.scene import SceneError
        allowed = list(mesh.cell_data.keys())
        if pts is not None:
            allowed += [f"{k} (with --particles)" for k in pts.point_data.keys()]
        raise SceneError(f"--field: {field!r} is not in the snapshot, allowed one of "
                         f"{', '.join(allowed)}")
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    if on_particles:
        pl.add_mesh(mesh, scalars="density", preference="cell", cmap="Greys", show_edges=False,
                    show_scalar_bar=False)
    else:
        pl.add_mesh(mesh, scalars=field, preference="cell", cmap=cmap, show_edges=False,
                    scalar_bar_args={"title": field, "vertical": True})
    if particles and pts is not None and pts.n_points:
        if on_particles:
            import numpy as np
            v = np.asarray(pts[field], float)
            # a history variable such as peak_pressure spans decades (r^-3): a log scale over
            # the top 4 decades of the positive values (smaller ones, and zeros, at its foot)
            pos = v[v > 0]
            log = bool(pos.size and pos.max() > 100 * pos.min())
            scal = field
            if log:
                lo = max(pos.min(), 1e-4 * pos.max())
                scal = f"{field} (log)"
                pts[scal] = np.maximum(v, lo)
            pl.add_mesh(pts, scalars=scal, cmap=cmap, point_size=4, log_scale=log,
                        render_points_as_spheres=False,
                        scalar_bar_args={"title": scal, "vertical": True})
        else:
            pl.add_mesh(pts, color="white", point_size=3, render_points_as_spheres=False)
    pl.add_text(f"{run_dir.name}  t = {t:.4g}", font_size=10)
    pl.view_xy()
    pl.camera.tight(padding=0.05, adjust_render_window=False)
    out = Path(out) if out else run_dir / f"{field}.png"
    pl.screenshot(str(out))
    pl.close()
    return out
