"""Materials and their equations of state (ideal gas, three-term, void) and the pressure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from .validate import SceneError, _num


# ---------------------------------------------------------------------------------- EOS
@dataclass(frozen=True)
class IdealGas:
    """P = (gamma - 1) rho e."""
    gamma: float

    def __post_init__(self):
        _num("gamma", self.gamma, lo=1.0, lo_open=True)

    def params(self):
        """(gamma, rho0, c0, n) of the three-term form the kernels evaluate."""
        return (float(self.gamma), 1.0, 0.0, 1.0)


@dataclass(frozen=True)
class ThreeTerm:
    """P = (rho0 c0^2 / n) [(rho/rho0)^n - 1] + (gamma - 1) rho e   (the paper's §9)."""
    rho0: float
    c0: float
    n: float
    gamma: float

    def __post_init__(self):
        _num("rho0", self.rho0, lo=0.0, lo_open=True)
        _num("c0", self.c0, lo=0.0)
        _num("n", self.n, lo=0.0, lo_open=True)
        _num("gamma", self.gamma, lo=1.0, lo_open=True)

    def params(self):
        return (float(self.gamma), float(self.rho0), float(self.c0), float(self.n))


@dataclass(frozen=True)
class Void:
    """Vacuum: zero mass, zero pressure (the multi-material issue uses it)."""

    def params(self):
        return (2.0, 1.0, 0.0, 1.0)


EOS = Union[IdealGas, ThreeTerm, Void]


def pressure(eos: EOS, rho, e):
    """The EOS in NumPy (set-up, boundary states, exact checks); the kernels inline the same."""
    if isinstance(eos, Void):
        return np.zeros_like(np.asarray(rho, float))
    g, r0, c0, n = eos.params()
    p = (g - 1.0) * np.asarray(rho, float) * e
    if c0 > 0:
        p = p + r0 * c0 * c0 / n * ((np.asarray(rho, float) / r0) ** n - 1.0)
    return p


@dataclass(frozen=True)
class Material:
    name: str
    eos: EOS

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise SceneError(f"material name: expected an identifier, got {self.name!r}")
        if not isinstance(self.eos, (IdealGas, ThreeTerm, Void)):
            raise SceneError(f"material {self.name}: eos must be IdealGas, ThreeTerm or Void")
