"""mmpc: 2D multi-material gas dynamics on a fixed grid by Lagrange + remap (EGAK's scheme), the
ground for the monotone particle method. `import mmpc` gives the scene, `mmpc.run` and readers.

The scene layer (mmpc.scene and what it is made of) is pure Python: importing mmpc or
mmpc.scene loads no compiled kernel; run, run_case, Result, Snapshot and the readers are
imported on first use (docs/decisions.md, "The scene layer imports no kernel")."""


def _interrupted_while_importing():
    """Ctrl-C while the `mmpc` command imports (numpy, before mmpc.cli.main can catch it): one
    line and the shell's 130, as main() gives later; in a library import the caller
    re-raises."""
    import os
    import sys
    if os.path.basename(sys.argv[0] if sys.argv else "") == "mmpc":
        sys.stderr.write("mmpc: interrupted\n")
        raise SystemExit(130) from None


try:
    from .scene import (Annulus, Boundaries, Boundary, Circle, Control, Effects, Everywhere,
                        Grid, HalfPlane, IdealGas, Material, Numerics, Particles, Predicate,
                        Rect, Region, Scene, SceneError, ThreeTerm, Void)
    from .params import Param
except KeyboardInterrupt:
    _interrupted_while_importing()
    raise

__version__ = "0.1.0"
__all__ = ["Annulus", "Boundaries", "Boundary", "Circle", "Control", "Effects", "Everywhere",
           "Grid", "HalfPlane", "IdealGas", "Material", "Numerics", "Particles", "Predicate",
           "Rect", "Region", "Scene", "SceneError", "ThreeTerm", "Void", "Param", "Result",
           "Snapshot", "run", "run_case", "read_grid", "read_points", "read_series"]

# the names that need the solver (its kernels) or the VTK readers, by the module that has them
_LATER = {"run": "runner", "Result": "runner", "Snapshot": "runner", "run_case": "api",
          "read_grid": "io", "read_points": "io", "read_series": "io"}


def __getattr__(name):
    if name in _LATER:
        import importlib
        value = getattr(importlib.import_module(f".{_LATER[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mmpc' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LATER))
