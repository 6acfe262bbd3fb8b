"""The shapes a region covers: everywhere, rectangles, circles, annuli, half-planes, predicates."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .validate import SceneError, _num


# ---------------------------------------------------------------------------------- shapes
class Shape:
    """A region of the plane (x, y). `contains` is vectorised; `fraction` gives the true-volume
    fraction of each cell covered (exact where the shape allows, else sub-sampled)."""
    exact = False

    def contains(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Everywhere(Shape):
    def contains(self, x, y):
        return np.ones(np.broadcast(x, y).shape, bool)


@dataclass(frozen=True)
class Rect(Shape):
    x0: float
    x1: float
    y0: float
    y1: float
    exact = True

    def __post_init__(self):
        for n in ("x0", "x1", "y0", "y1"):
            _num(f"Rect.{n}", getattr(self, n))
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise SceneError(f"Rect: need x0 < x1 and y0 < y1, got {self}")

    def contains(self, x, y):
        return (x >= self.x0) & (x <= self.x1) & (y >= self.y0) & (y <= self.y1)


@dataclass(frozen=True)
class Circle(Shape):
    """A disc in planar geometry; a sphere (a disc in the r-z half-plane) in axisymmetric."""
    xc: float
    yc: float
    r: float

    def __post_init__(self):
        _num("Circle.xc", self.xc)
        _num("Circle.yc", self.yc)
        _num("Circle.r", self.r, lo=0.0, lo_open=True)

    def contains(self, x, y):
        return (x - self.xc) ** 2 + (y - self.yc) ** 2 <= self.r ** 2


@dataclass(frozen=True)
class Annulus(Shape):
    """r0 <= |(x, y) - (xc, yc)| <= r1 (a spherical shell in r-z)."""
    xc: float
    yc: float
    r0: float
    r1: float

    def __post_init__(self):
        _num("Annulus.r0", self.r0, lo=0.0)
        _num("Annulus.r1", self.r1, lo=self.r0, lo_open=True)

    def contains(self, x, y):
        d2 = (x - self.xc) ** 2 + (y - self.yc) ** 2
        return (d2 >= self.r0 ** 2) & (d2 <= self.r1 ** 2)


@dataclass(frozen=True)
class HalfPlane(Shape):
    """Points with nx * x + ny * y <= c."""
    nx: float
    ny: float
    c: float

    def __post_init__(self):
        if _num("HalfPlane.nx", self.nx) == 0 and _num("HalfPlane.ny", self.ny) == 0:
            raise SceneError("HalfPlane: the normal (nx, ny) must not be zero")

    def contains(self, x, y):
        return self.nx * x + self.ny * y <= self.c


@dataclass(frozen=True)
class Predicate(Shape):
    """Any vectorised predicate f(x, y) -> bool array, evaluated at (sub-)cell centres."""
    fn: Callable

    def __post_init__(self):
        if not callable(self.fn):
            raise SceneError("Predicate: fn must be callable f(x, y) -> bool array")

    def contains(self, x, y):
        return np.asarray(self.fn(x, y), bool)
