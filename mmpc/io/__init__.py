"""Output: VTK series (.vtr grids, .pvtr indices of a parallel run's pieces, .vts moving meshes,
.vtp particles, run.pvd), summary.json, checkpoints.

Every file is written to a temporary name in the same folder and moved into place, so a run
killed mid-write leaves the previous complete file readable.
"""
from .atomic import atomic_path, write_json
from .vtk import (piece_extent, read_grid, read_points, read_series, snapshot_files, write_grid,
                  write_pgrid, write_points, write_pvd, write_structured)
from .checkpoint import load_checkpoint, save_checkpoint, save_piece

__all__ = ["atomic_path", "write_json", "piece_extent", "read_grid", "read_points", "read_series",
           "snapshot_files", "write_grid", "write_pgrid", "write_points", "write_pvd",
           "write_structured",
           "load_checkpoint", "save_checkpoint", "save_piece"]
