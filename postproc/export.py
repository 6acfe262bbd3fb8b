"""`mmpc export DIR --format xdmf|vtu`: the run's time series through meshio, for tools that do
not read .vtr/.vtp/.pvd (VisIt, meshio users). Grid cells become quads with their cell data,
particles vertex cells with their point data."""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np


def grid_mesh(snap):
    """meshio.Mesh of a grid snapshot (read_grid dict): quads, cell data, point velocity."""
    import meshio
    if "X" in snap:  # a moving (Lagrangian) mesh: node coordinates (ny+1, nx+1)
        X, Y = snap["X"], snap["Y"]
        ny, nx = X.shape[0] - 1, X.shape[1] - 1
    else:
        x, y = snap["x"], snap["y"]
        nx, ny = len(x) - 1, len(y) - 1
        X, Y = np.meshgrid(x, y)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    k, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    n0 = (k * (nx + 1) + i).ravel()
    quads = np.column_stack([n0, n0 + 1, n0 + nx + 2, n0 + nx + 1])
    coords = ("x", "y", "X", "Y")
    cell_data = {name: [a.ravel()] for name, a in snap.items()
                 if name not in coords and a.shape == (ny, nx)}
    point_data = {name: a.reshape(-1, a.shape[-1]) if a.ndim == 3 else a.ravel()
                  for name, a in snap.items()
                  if name not in coords and a.shape[:2] == (ny + 1, nx + 1)}
    return meshio.Mesh(pts, [("quad", quads)], cell_data=cell_data, point_data=point_data)


def particle_mesh(p):
    import meshio
    n = len(p["x"])
    pts = np.column_stack([p["x"], p["y"], np.zeros(n)])
    data = {k: v for k, v in p.items() if k not in ("x", "y")}
    return meshio.Mesh(pts, [("vertex", np.arange(n).reshape(-1, 1))], point_data=data)


@contextmanager
def _cwd(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def export(run_dir, fmt="xdmf", out=None):
    """Write the series of run_dir as XDMF (+HDF5) time series or one .vtu per snapshot into
    `out` (default run_dir/export). Returns the files written."""
    import meshio
    from mmpc.io import read_grid, read_points, read_series
    from mmpc.scene import SceneError
    if fmt not in ("xdmf", "vtu"):
        raise SceneError(f"--format: got {fmt!r}, allowed one of xdmf, vtu")
    run_dir = Path(run_dir)
    out = Path(out) if out else run_dir / "export"
    out.mkdir(parents=True, exist_ok=True)
    series = read_series(run_dir)
    parts = [(t, f.with_name(f.name.replace("grid_", "particles_")).with_suffix(".vtp"))
             for t, f in series]
    written = []
    if fmt == "vtu":
        for j, (t, f) in enumerate(series):
            path = out / f"grid_{j:04d}.vtu"
            meshio.write(path, grid_mesh(read_grid(f)))
            written.append(path)
            if parts[j][1].exists():
                path = out / f"particles_{j:04d}.vtu"
                meshio.write(path, particle_mesh(read_points(parts[j][1])))
                written.append(path)
        return written
    if str(series[0][1]).endswith(".vts"):
        # an XDMF time series here holds one mesh; a Lagrangian run's mesh moves
        raise SceneError("--format xdmf: this run's mesh moves (remap off); use --format vtu "
                         "(one file per snapshot, each with its own nodes)")
    first = grid_mesh(read_grid(series[0][1]))
    with _cwd(out):  # meshio writes the .h5 beside the working directory
        with meshio.xdmf.TimeSeriesWriter("grid.xdmf") as w:
            w.write_points_cells(first.points, first.cells)
            for t, f in series:
                m = grid_mesh(read_grid(f))
                w.write_data(t, cell_data=m.cell_data, point_data=m.point_data)
    written += [out / "grid.xdmf", out / "grid.h5"]
    if all(p.exists() for _, p in parts):
        for j, (t, p) in enumerate(parts):  # particle counts change: one file per snapshot
            path = out / f"particles_{j:04d}.vtu"
            meshio.write(path, particle_mesh(read_points(p)))
            written.append(path)
    return written
