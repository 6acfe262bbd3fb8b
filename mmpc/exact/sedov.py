"""Sedov-Taylor point blast into a cold uniform gas (planar nu=1, cylindrical 2, spherical 3).

Self-similar form, delta = 2 / (nu + 2), xi = r / R(t), R = (E t^2 / (alpha rho0))^(1/(nu+2)):
    u = delta (r / t) V(xi),   rho = rho0 G(xi),   p = rho0 (delta r / t)^2 P(xi).
Continuity, momentum and entropy give, with X = d/d ln xi,
    (V - 1) XG + G XV                          = -nu V G
    delta (V - 1) XV + delta XP / G             = V - delta V^2 - 2 delta P / G
    delta (V - 1) (XP / P - gamma XG / G)       = 2 - 2 delta V
integrated inward from the strong-shock state at xi = 1: V = 2/(g+1), G = (g+1)/(g-1),
P = 2/(g+1). The energy integral gives alpha:
    alpha = sigma delta^2 int_0^1 (G V^2 / 2 + P / (g - 1)) xi^(nu+1) dxi,
sigma = 2 (planar, both sides of the plane), 2 pi, 4 pi. E is the total blast energy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

SIGMA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


def _rhs(lnxi, y, nu, g, d):
    """d/d ln xi of (ln G, V, ln P): logs keep the steps large as G -> 0 and P -> xi^-2."""
    G, V, P = math.exp(y[0]), y[1], math.exp(y[2])
    A = np.array([[V - 1.0, G, 0.0],
                  [0.0, d * (V - 1.0), d / G],
                  [-d * (V - 1.0) * g / G, 0.0, d * (V - 1.0) / P]])
    b = np.array([-nu * V * G, V - d * V * V - 2.0 * d * P / G, 2.0 - 2.0 * d * V])
    XG, XV, XP = np.linalg.solve(A, b)
    return [XG / G, XV, XP / P]


@lru_cache(maxsize=32)
def _profile(nu: int, gamma: float):
    """Tabulated (xi, G, V, P) on ln xi in [-40, 0] and alpha.

    V -> 1/gamma towards the centre, where the ODEs turn stiff; once |V - 1/gamma| < 1e-6 the
    centre's asymptotic form is used: G ~ xi^(nu/(gamma-1)), P ~ xi^-2, V = 1/gamma.
    """
    d = 2.0 / (nu + 2.0)
    y0 = [math.log((gamma + 1) / (gamma - 1)), 2 / (gamma + 1), math.log(2 / (gamma + 1))]
    near_centre = lambda x, y, *a: abs(y[1] - 1.0 / gamma) - 1e-6
    near_centre.terminal = True
    from scipy.integrate import solve_ivp  # here: only a Sedov solution loads scipy
    sol = solve_ivp(_rhs, (0.0, -40.0), y0, args=(nu, gamma, d), method="DOP853",
                    rtol=1e-11, atol=1e-12, dense_output=True, events=near_centre)
    if sol.status < 0:  # pragma: no cover
        raise ArithmeticError(f"Sedov profile integration failed: {sol.message}")
    lm = sol.t[-1]
    ln1 = np.linspace(lm, 0.0, 20001)
    lnG, V, lnP = sol.sol(ln1)
    ln0 = np.linspace(-40.0, lm, 2001)[:-1]
    lnG0 = lnG[0] + nu / (gamma - 1.0) * (ln0 - lm)
    lnP0 = lnP[0] - 2.0 * (ln0 - lm)
    lnxi = np.concatenate([ln0, ln1])
    G = np.exp(np.concatenate([lnG0, lnG]))
    V = np.concatenate([np.full_like(ln0, 1.0 / gamma), V])
    P = np.exp(np.concatenate([lnP0, lnP]))
    xi = np.exp(lnxi)
    integrand = (0.5 * G * V * V + P / (gamma - 1.0)) * xi ** (nu + 2)  # d xi = xi d ln xi
    alpha = SIGMA[nu] * d * d * np.trapezoid(integrand, lnxi)
    return xi, G, V, P, alpha


@dataclass(frozen=True)
class Sedov:
    """The exact solution for blast energy E (total, whole space) in ambient density rho0."""
    E: float
    rho0: float
    gamma: float
    nu: int = 3

    @property
    def alpha(self):
        return _profile(self.nu, float(self.gamma))[4]

    def shock_radius(self, t):
        return (self.E * t * t / (self.alpha * self.rho0)) ** (1.0 / (self.nu + 2))

    def post_shock_pressure_at(self, r):
        """p_s(R) = 2 rho0 D^2 / (g + 1) when the shock passes radius r (= 8E/(25(g+1) alpha r^3)
        in 3D)."""
        d = 2.0 / (self.nu + 2)
        D2 = d * d * self.E / (self.alpha * self.rho0 * np.asarray(r, float) ** self.nu)
        return 2.0 * self.rho0 * D2 / (self.gamma + 1.0)

    def profile(self, r, t):
        """(rho, u, p) at radii r and time t; the undisturbed cold gas outside the shock."""
        r = np.asarray(r, float)
        xi_t, G, V, P, _ = _profile(self.nu, float(self.gamma))
        R = self.shock_radius(t)
        xi = r / R
        inside = xi < 1.0
        d = 2.0 / (self.nu + 2)
        xc = np.clip(xi, xi_t[0], 1.0)
        rho = np.where(inside, self.rho0 * np.interp(xc, xi_t, G), self.rho0)
        u = np.where(inside, d * r / t * np.interp(xc, xi_t, V), 0.0)
        p = np.where(inside, self.rho0 * (d * r / t) ** 2 * np.interp(xc, xi_t, P), 0.0)
        return rho, u, p
