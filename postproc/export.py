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
    from mmpc.scene import SceneError
    if fmt not in ("xdmf", "vtu"):
        raise SceneError(f"--format: got {fmt!r}, allowed one of xdmf, vtu")
    run_dir = Path(run_dir).resolve()  # absolute: the xdmf writer changes directory
    series = run_series(run_dir)
    out = Path(out).resolve() if out else run_dir / "export"
    if out.exists() and not out.is_dir():
        raise SceneError(f"--out: {out} is a file, not a folder")
    parts = _particle_files(run_dir, series)
    for _, f in list(series) + list(parts):  # every snapshot there before any file is written
        if not Path(f).is_file():
            raise SceneError(f"snapshot {f} is missing (run.pvd lists it); nothing exported")
    made = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SceneError(f"--out: cannot make the folder {out} ({e.strerror})") from None
    before = {f: f.stat().st_mtime_ns for f in out.iterdir() if f.is_file()}
    try:
        return _export(out, fmt, series, parts)
    except BaseException:  # a snapshot that reads back damaged, a full disk: nothing partial
        for f in out.iterdir():  # what this export wrote or rewrote goes
            if f.is_file() and before.get(f) != f.stat().st_mtime_ns:
                f.unlink()
        if made:
            try:
                out.rmdir()
            except OSError:
                pass
        raise


def _export(out, fmt, series, parts):
    import meshio
    from mmpc.io import read_points, write_pvd
    from mmpc.scene import SceneError
    written, indexes = [], []  # returned as indexes (.pvd) + data files, each in time order

    def write_vtu(name, files, mesh_of):  # one .vtu a snapshot, and a .pvd of their times
        entries = []
        for j, (t, f) in enumerate(files):
            path = out / f"{name}_{j:04d}.vtu"
            meshio.write(path, mesh_of(f))
            written.append(path)
            entries.append((t, path.name))
        if entries:
            write_pvd(out / f"{name}.pvd", entries)
            indexes.append(out / f"{name}.pvd")

    def write_particles():  # particle counts change: one file a snapshot in either format
        write_vtu("particles", parts, lambda p: particle_mesh(read_points(p)))

    if fmt == "vtu":
        write_vtu("grid", series, lambda f: grid_mesh(_read_grid(f)))
        write_particles()
        return indexes + written
    if str(series[0][1]).endswith(".vts"):
        # an XDMF time series here holds one mesh; a Lagrangian run's mesh moves
        raise SceneError("--format xdmf: this run's mesh moves (remap off); use --format vtu "
                         "(one file per snapshot, each with its own nodes)")
    first = grid_mesh(_read_grid(series[0][1]))
    with _cwd(out):  # meshio writes the .h5 beside the working directory
        with meshio.xdmf.TimeSeriesWriter("grid.xdmf") as w:
            w.write_points_cells(first.points, first.cells)
            for t, f in series:
                m = grid_mesh(_read_grid(f))
                w.write_data(t, cell_data=m.cell_data, point_data=m.point_data)
    written += [out / "grid.xdmf", out / "grid.h5"]
    write_particles()
    return indexes + written


def run_series(run_dir):
    """The grid series of a run folder, or one line saying why there is none."""
    from mmpc.io import read_series
    from mmpc.scene import SceneError
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise SceneError(f"{run_dir}: no such run folder")
    if not (run_dir / "run.pvd").is_file():
        raise SceneError(f"{run_dir}: no run.pvd (not a run folder, or a run that wrote nothing)")
    try:
        series = read_series(run_dir)
    except Exception as e:  # a damaged index
        raise SceneError(f"{run_dir / 'run.pvd'} is damaged ({e})") from None
    if not series:
        raise SceneError(f"{run_dir / 'run.pvd'} lists no snapshot")
    return series


def _particle_files(run_dir, series):
    """(t, path) of the particle clouds run.pvd lists (part 1); older runs: by name."""
    from mmpc.io import read_series
    parts = read_series(run_dir, part=1)
    if not parts:
        parts = [(t, f.with_name(f.name.replace("grid_", "particles_")).with_suffix(".vtp"))
                 for t, f in series]
        parts = [(t, p) for t, p in parts if p.exists()]
    return parts


def _read_grid(path):
    """A snapshot's arrays; an unreadable or empty snapshot is one line, never an empty
    export."""
    from mmpc.io import read_grid
    from mmpc.scene import SceneError
    if not Path(path).is_file():
        raise SceneError(f"snapshot {path} is missing")
    snap = read_grid(path)
    if "density" not in snap or snap["density"].size == 0:
        raise SceneError(f"snapshot {path} reads back empty (damaged?)")
    return snap
