"""Output: VTK series (.vtr grids, .vts moving meshes, .vtp particles, run.pvd), summary.json, checkpoints.

Every file is written to a temporary name in the same folder and moved into place, so a run
killed mid-write leaves the previous complete file readable.
"""
from .atomic import atomic_path, write_json
from .vtk import (read_grid, read_points, read_series, write_grid, write_points, write_pvd,
                  write_structured)
from .checkpoint import load_checkpoint, save_checkpoint

__all__ = ["atomic_path", "write_json", "read_grid", "read_points", "read_series", "write_grid",
           "write_points", "write_pvd", "write_structured",
           "load_checkpoint", "save_checkpoint"]
