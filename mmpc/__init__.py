"""mmpc: 2D multi-material gas dynamics on a fixed grid by Lagrange + remap (EGAK's scheme), the
ground for the monotone particle method. `import mmpc` gives the scene, `mmpc.run` and readers."""
from .scene import (Annulus, Boundaries, Boundary, Circle, Control, Effects, Everywhere, Grid,
                    HalfPlane,
                    IdealGas, Material, Numerics, Particles, Predicate, Rect, Region, Scene,
                    SceneError,
                    ThreeTerm, Void)
from .cases import Param
from .runner import Result, Snapshot, run
from .api import run_case
from .io import read_grid, read_points, read_series

__version__ = "0.1.0"
__all__ = ["Annulus", "Boundaries", "Boundary", "Circle", "Control", "Effects", "Everywhere", "Grid",
           "HalfPlane", "IdealGas", "Material", "Numerics", "Particles", "Predicate", "Rect", "Region",
           "Scene", "SceneError", "ThreeTerm", "Void", "Param", "Result", "Snapshot", "run",
           "run_case", "read_grid", "read_points", "read_series"]
