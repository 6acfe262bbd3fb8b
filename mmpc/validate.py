"""The one-line checks every scene class runs on construction: a bad value raises SceneError
naming the field and the allowed range."""
from __future__ import annotations

import math

import numpy as np


class SceneError(ValueError):
    """A scene (or a parameter given to a case) that cannot be run. The message is one line."""


def _num(name: str, v, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    """Check one number; return it as float (or int). Message: 'name: got v, allowed ...'."""
    if isinstance(v, (complex, np.complexfloating)):
        raise SceneError(f"{name}: expected a real number, got {v!r} (complex)")
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SceneError(f"{name}: expected a number, got {v!r}")
    if integer and not float(v).is_integer():
        raise SceneError(f"{name}: expected an integer, got {v!r}")
    if not math.isfinite(float(v)):
        raise SceneError(f"{name}: must be finite, got {v!r}")
    x = int(v) if integer else float(v)
    lo_s = "" if lo is None else ("(" if lo_open else "[") + f"{lo}"
    hi_s = "" if hi is None else f"{hi}" + (")" if hi_open else "]")
    rng = f"{lo_s or '(-inf'}, {hi_s or 'inf)'}"
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise SceneError(f"{name}: got {v!r}, allowed {rng}")
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise SceneError(f"{name}: got {v!r}, allowed {rng}")
    return x


def _choice(name: str, v, allowed):
    if v not in allowed:
        raise SceneError(f"{name}: got {v!r}, allowed one of {', '.join(map(str, allowed))}")
    return v


def unsteady(v) -> bool:
    """A velocity given as f(x, y, t) (a time-dependent frozen field) rather than f(x, y)."""
    if not callable(v):
        return False
    import inspect
    try:
        ps = [p for p in inspect.signature(v).parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        return False
    return len(ps) >= 3


def _vec2(name: str, v):
    if callable(v):
        return v
    try:
        a, b = v
    except (TypeError, ValueError):
        raise SceneError(f"{name}: expected a pair (ux, uy) or a callable f(x, y) or "
                         f"f(x, y, t), got {v!r}")
    return (_num(f"{name}[0]", a), _num(f"{name}[1]", b))
