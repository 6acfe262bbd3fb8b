"""Cases: modules in cases/ (or any script) with PARAMS, scene(**params) and maybe analyse().

A case declares its parameters as `PARAMS = {"nx": Param(200, "cells along x", lo=1), ...}`;
`--set KEY=VALUE` is parsed by the declared type and range, and refused in one line otherwise.
"""
from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Tuple

from .scene import SceneError

CASES_DIR = Path(__file__).resolve().parent.parent / "cases"


@dataclass(frozen=True)
class Param:
    default: Any
    help: str = ""
    lo: Optional[float] = None
    hi: Optional[float] = None
    choices: Optional[Tuple] = None
    lo_open: bool = False

    def parse(self, key: str, text):
        """A value from the command line (str) or Python; raises SceneError in one line."""
        kind = type(self.default)
        if kind is bool:
            if isinstance(text, bool):
                v = text
            elif str(text).lower() in ("1", "true", "yes", "on"):
                v = True
            elif str(text).lower() in ("0", "false", "no", "off"):
                v = False
            else:
                raise SceneError(f"{key}: expected true or false, got {text!r}")
        elif kind is int:
            try:
                v = int(str(text), 10) if isinstance(text, str) else text
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ValueError
            except ValueError:
                raise SceneError(f"{key}: expected an integer, got {text!r}") from None
        elif kind is float:
            try:
                v = float(text)
                if isinstance(text, bool):
                    raise ValueError
            except (TypeError, ValueError):
                raise SceneError(f"{key}: expected a number, got {text!r}") from None
            if not math.isfinite(v):
                raise SceneError(f"{key}: must be finite, got {text!r}")
        else:
            v = str(text)
        if self.choices is not None and v not in self.choices:
            raise SceneError(f"{key}: got {text!r}, allowed one of "
                             f"{', '.join(map(str, self.choices))}")
        if kind in (int, float):
            lo_bad = self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo))
            hi_bad = self.hi is not None and v > self.hi
            if lo_bad or hi_bad:
                lo = "(-inf" if self.lo is None else ("(" if self.lo_open else "[") + f"{self.lo}"
                hi = "inf)" if self.hi is None else f"{self.hi}]"
                raise SceneError(f"{key}: got {text!r}, allowed {lo}, {hi}")
        return v


def list_cases():
    return sorted(p.stem for p in CASES_DIR.glob("*.py") if not p.stem.startswith("_"))


def load_case(name_or_path: str):
    """The case module for a name in cases/ or a path to a script."""
    p = Path(name_or_path)
    if p.suffix == ".py" and p.exists():
        path = p
    else:
        path = CASES_DIR / f"{name_or_path}.py"
        if not path.exists():
            raise SceneError(f"case: unknown case {name_or_path!r}, allowed one of "
                             f"{', '.join(list_cases())} or a path to a case script")
    spec = importlib.util.spec_from_file_location(f"mmpc_case_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for attr in ("PARAMS", "scene"):
        if not hasattr(mod, attr):
            raise SceneError(f"case {path}: must define {attr}")
    return mod


def describe(mod) -> str:
    return (mod.__doc__ or "").strip().splitlines()[0] if mod.__doc__ else ""


# Keys every case takes (they change the scene's particles, not the case's own parameters).
GENERIC = {
    "history": Param("", "Lagrangian history variables on particles, a comma list of "
                         "peak_pressure, peak_density, burn_fraction, peak_cell_pressure, "
                         "origin_x, origin_y"),
    "burn_k": Param(1.0, "burn_fraction rate k", lo=0.0),
    "burn_pref": Param(1.0, "burn_fraction reference pressure", lo=0.0, lo_open=True),
    "burn_m": Param(1.0, "burn_fraction pressure exponent", lo=0.0, hi=10.0),
    "remap": Param(True, "the Eulerian remap (false: a pure Lagrangian run on a moving mesh)"),
}


def resolve_params(mod, overrides: dict) -> dict:
    """Defaults updated by overrides (strings or values), each parsed by its Param. The
    GENERIC keys are included only when given."""
    params = {k: p.default for k, p in mod.PARAMS.items()}
    for k, v in overrides.items():
        if k in GENERIC and k not in mod.PARAMS:
            params[k] = GENERIC[k].parse(k, v)
            continue
        if k not in mod.PARAMS:
            raise SceneError(f"--set {k}: unknown parameter, allowed one of "
                             f"{', '.join(list(mod.PARAMS) + list(GENERIC))}")
        params[k] = mod.PARAMS[k].parse(k, v)
    return params


def parse_sets(items) -> dict:
    out = {}
    for item in items or ():
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected KEY=VALUE")
        k, v = item.split("=", 1)
        k = k.strip()
        if not k:
            raise SceneError(f"--set {item!r}: empty key")
        out[k] = v.strip()
    return out


def build(mod, params: dict, method: Optional[str] = None, coverage: Optional[str] = None):
    """The case's scene with its resolved parameters recorded on it; `method` (grid, mpm, pic)
    overrides how the case's particle materials are treated."""
    import dataclasses
    generic = {k: params[k] for k in GENERIC if k in params and k not in mod.PARAMS}
    sc = mod.scene(**{k: v for k, v in params.items() if k not in generic})
    if method is not None:
        if method != "grid" and not sc.particles.materials:
            raise SceneError(f"--method {method}: case {sc.name!r} declares no particle "
                             "materials, allowed: grid")
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles, method=method))
    if coverage is not None:
        if not sc.particles.materials:
            raise SceneError(f"--particles {coverage}: case {sc.name!r} declares no particle "
                             "materials")
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles,
                                                                   coverage=coverage))
    if "remap" in generic:
        sc = dataclasses.replace(sc, effects=dataclasses.replace(sc.effects,
                                                                 remap=generic["remap"]))
    if generic:
        po = sc.particles
        burn = tuple(generic.get(k, d) for k, d in zip(("burn_k", "burn_pref", "burn_m"),
                                                       po.burn))
        hist = generic.get("history")
        hist = po.history if hist is None else tuple(h.strip() for h in hist.split(",")
                                                     if h.strip())
        po = dataclasses.replace(po, history=hist, burn=burn)
        sc = dataclasses.replace(sc, particles=po)
    return dataclasses.replace(sc, params=dict(params))
