"""A case's parameters: `Param` declares one (default, help, range or choices) and parses a value
from `--set KEY=VALUE` or Python, refusing a bad one in one line; `Params` is the resolved set,
frozen, that a case's `scene(p)` reads as `p.nx`."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple

from .scene import SceneError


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


class Params:
    """The resolved parameters of one case as read-only attributes (`p.nx`), in PARAMS' order.
    Reading a name the case does not declare raises AttributeError naming the case and the
    names it has; nothing can be set or deleted."""
    __slots__ = ("_case", "_values")

    def __init__(self, case: str, values: dict):
        object.__setattr__(self, "_case", case)
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, key):
        if key.startswith("__"):  # copy, pickle and friends probe for these
            raise AttributeError(key)
        values = object.__getattribute__(self, "_values")
        if key in values:
            return values[key]
        raise AttributeError(f"case {self._case!r} has no parameter {key!r}, allowed one of "
                             f"{', '.join(values) or '(none)'}")

    def __setattr__(self, key, value):
        raise AttributeError(f"case {self._case!r}: parameters are read-only (set {key} with "
                             f"--set {key}=VALUE or run_case({key}=...))")

    def __delattr__(self, key):
        self.__setattr__(key, None)

    def __dir__(self):
        return list(self._values)

    def __eq__(self, other):
        return (isinstance(other, Params) and self._case == other._case
                and self._values == other._values)

    def __hash__(self):
        return hash((self._case, tuple(self._values.items())))

    def __reduce__(self):  # copy and pickle rebuild it through __init__
        return Params, (self._case, self._values)

    def __repr__(self):
        items = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"Params({self._case}: {items})"

    def asdict(self) -> dict:
        """A copy of the values as a dict."""
        return dict(self._values)


def parse_sets(items) -> dict:
    """`--set KEY=VALUE` items as {KEY: "VALUE"} (parsed later by each key's Param)."""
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


# Keys every case takes (they change the scene's particles and effects, not the case's own
# parameters, so its scene() never sees them: mmpc.cases.build applies them).
GENERIC = {
    "history": Param("", "Lagrangian history variables on particles, a comma list of "
                         "peak_pressure, peak_density, burn_fraction, peak_cell_pressure, "
                         "origin_x, origin_y"),
    "burn_k": Param(1.0, "burn_fraction rate k", lo=0.0),
    "burn_pref": Param(1.0, "burn_fraction reference pressure", lo=0.0, lo_open=True),
    "burn_m": Param(1.0, "burn_fraction pressure exponent", lo=0.0, hi=10.0),
    "remap": Param(True, "the Eulerian remap (false: a pure Lagrangian run on a moving mesh)"),
}


def resolve(declared: dict, overrides: dict) -> dict:
    """The declared defaults updated by overrides (strings or values), each parsed by its Param;
    the GENERIC keys a case does not declare itself are included only when given."""
    params = {k: p.default for k, p in declared.items()}
    for k, v in overrides.items():
        if k in GENERIC and k not in declared:
            params[k] = GENERIC[k].parse(k, v)
            continue
        if k not in declared:
            raise SceneError(f"--set {k}: unknown parameter, allowed one of "
                             f"{', '.join(list(declared) + list(GENERIC))}")
        params[k] = declared[k].parse(k, v)
    return params


# The declarations the cases share, each made here once (cases/*.py).
CFL = Param(0.5, "Courant number", lo=0.0, hi=1.0, lo_open=True)
REMAP_ORDER = Param(2, "1 donor cell, 2 van Leer, 3 PPM", choices=(1, 2, 3))
GAS_DYNAMICS = Param("auto", "auto (inferred), on or off", choices=("auto", "on", "off"))


def control_params(t_end: Optional[float], outputs: int, *, t_end_hi: Optional[float] = None,
                   t_end_help: str = "end time", remap_order: bool = True) -> dict:
    """A case's run-control parameters, in this order: t_end (its default and upper bound; None:
    the case sets the end time itself), cfl, remap_order (unless False: a case whose remap
    has no order to choose), outputs (the snapshots after t = 0); splat into PARAMS."""
    out = {}
    if t_end is not None:
        out["t_end"] = Param(float(t_end), t_end_help, lo=0.0, lo_open=True, hi=t_end_hi)
    out["cfl"] = CFL
    if remap_order:
        out["remap_order"] = REMAP_ORDER
    out["outputs"] = Param(int(outputs), "snapshots after t = 0", lo=1)
    return out


def cells(nx: int, ny: Optional[int] = None, *, x: str = "cells along x",
          y: str = "cells along y") -> dict:
    """A case's grid resolution parameters nx (and ny, unless None), with their help; splat
    into PARAMS."""
    out = {"nx": Param(int(nx), x, lo=1)}
    if ny is not None:
        out["ny"] = Param(int(ny), y, lo=1)
    return out


def ppc(default: int, of: str = "", hi: int = 64) -> Param:
    """Particles per cell at seeding (Particles.ppc) in `of` (the case's particle materials)."""
    return Param(int(default), "particles per cell" + (f" in {of}" if of else "") + " (mpm, pic)",
                 lo=1, hi=hi)
