"""Exact Riemann solver for ideal gases (Toro, Riemann Solvers and Numerical Methods, ch. 4).

Each side has its own gamma (two-material shock tubes). Handles a zero-pressure state (a cold
gas: sound speed 0, any wave into it is a shock), vacuum on either side, and vacuum generated
between two strong rarefactions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _sound(g, rho, p):
    return math.sqrt(g * p / rho) if rho > 0 and p > 0 else 0.0


def _f(p, rho, pk, g):
    """Toro's f_K(p) and the velocity change across the K wave."""
    if rho <= 0:
        return 0.0
    if p > pk or pk == 0.0:
        A = 2.0 / ((g + 1.0) * rho)
        B = (g - 1.0) / (g + 1.0) * pk
        return (p - pk) * math.sqrt(A / (p + B)) if p + B > 0 else 0.0
    c = _sound(g, rho, pk)
    return 2.0 * c / (g - 1.0) * ((p / pk) ** ((g - 1.0) / (2.0 * g)) - 1.0)


@dataclass(frozen=True)
class RiemannSolution:
    rhoL: float
    uL: float
    pL: float
    rhoR: float
    uR: float
    pR: float
    gL: float
    gR: float
    p_star: float
    u_star: float
    vacuum: bool

    def sample(self, s):
        """(rho, u, p, gamma) at similarity coordinates s = (x - x0) / t (array)."""
        s = np.atleast_1d(np.asarray(s, float))
        out = np.array([self._sample1(v) for v in s]).T
        return out[0], out[1], out[2], out[3]

    def _left_fan(self, s, g, rho, u, p, c):
        fac = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * c) * (u - s)
        return (rho * fac ** (2.0 / (g - 1.0)),
                2.0 / (g + 1.0) * (c + (g - 1.0) / 2.0 * u + s),
                p * fac ** (2.0 * g / (g - 1.0)), g)

    def _right_fan(self, s, g, rho, u, p, c):
        fac = 2.0 / (g + 1.0) - (g - 1.0) / ((g + 1.0) * c) * (u - s)
        return (rho * fac ** (2.0 / (g - 1.0)),
                2.0 / (g + 1.0) * (-c + (g - 1.0) / 2.0 * u + s),
                p * fac ** (2.0 * g / (g - 1.0)), g)

    def _sample1(self, s):
        rL, uL, pL, rR, uR, pR, gL, gR = (self.rhoL, self.uL, self.pL, self.rhoR, self.uR,
                                          self.pR, self.gL, self.gR)
        cL, cR = _sound(gL, rL, pL), _sound(gR, rR, pR)
        if self.vacuum:
            # left wave: rarefaction to vacuum (or nothing if the left is vacuum)
            if rL > 0:
                head, front = uL - cL, uL + 2.0 * cL / (gL - 1.0)
                if s <= head:
                    return rL, uL, pL, gL
                if s < front:
                    return self._left_fan(s, gL, rL, uL, pL, cL)
            if rR > 0:
                head, front = uR + cR, uR - 2.0 * cR / (gR - 1.0)
                if s >= head:
                    return rR, uR, pR, gR
                if s > front:
                    return self._right_fan(s, gR, rR, uR, pR, cR)
            return 0.0, s, 0.0, (gL if s < 0 else gR)
        ps, us = self.p_star, self.u_star
        if s <= us:  # left of the contact
            if ps > pL:  # left shock
                if pL > 0:
                    sL = uL - cL * math.sqrt((gL + 1) / (2 * gL) * ps / pL + (gL - 1) / (2 * gL))
                    rs = rL * (ps / pL + (gL - 1) / (gL + 1)) / ((gL - 1) / (gL + 1) * ps / pL + 1)
                else:  # strong shock into a cold gas
                    rs = rL * (gL + 1) / (gL - 1)
                    sL = (rs * us - rL * uL) / (rs - rL)
                return (rL, uL, pL, gL) if s <= sL else (rs, us, ps, gL)
            shL = uL - cL
            cs = cL * (ps / pL) ** ((gL - 1) / (2 * gL))
            stL = us - cs
            if s <= shL:
                return rL, uL, pL, gL
            if s >= stL:
                return rL * (ps / pL) ** (1 / gL), us, ps, gL
            return self._left_fan(s, gL, rL, uL, pL, cL)
        # right of the contact
        if ps > pR:  # right shock
            if pR > 0:
                sR = uR + cR * math.sqrt((gR + 1) / (2 * gR) * ps / pR + (gR - 1) / (2 * gR))
                rs = rR * (ps / pR + (gR - 1) / (gR + 1)) / ((gR - 1) / (gR + 1) * ps / pR + 1)
            else:  # strong shock into a cold gas
                rs = rR * (gR + 1) / (gR - 1)
                sR = (rs * us - rR * uR) / (rs - rR)
            return (rR, uR, pR, gR) if s >= sR else (rs, us, ps, gR)
        shR = uR + cR
        cs = cR * (ps / pR) ** ((gR - 1) / (2 * gR))
        stR = us + cs
        if s >= shR:
            return rR, uR, pR, gR
        if s <= stR:
            return rR * (ps / pR) ** (1 / gR), us, ps, gR
        return self._right_fan(s, gR, rR, uR, pR, cR)


def riemann(rhoL, uL, pL, rhoR, uR, pR, gamma, gammaR=None) -> RiemannSolution:
    """Solve the Riemann problem; `gamma` is the left gas's (and the right's unless gammaR)."""
    gL = float(gamma)
    gR = float(gammaR if gammaR is not None else gamma)
    for name, v in (("rhoL", rhoL), ("rhoR", rhoR), ("pL", pL), ("pR", pR)):
        if v < 0 or not math.isfinite(v):
            raise ValueError(f"{name} must be finite and >= 0, got {v}")
    cL, cR = _sound(gL, rhoL, pL), _sound(gR, rhoR, pR)
    args = (rhoL, uL, pL, rhoR, uR, pR, gL, gR)
    if rhoL == 0 or rhoR == 0:
        return RiemannSolution(*args, 0.0, 0.0, True)
    g = lambda p: _f(p, rhoL, pL, gL) + _f(p, rhoR, pR, gR) + uR - uL
    if g(0.0) >= 0.0:  # the rarefactions' combined velocity span exceeds the jump: vacuum
        return RiemannSolution(*args, 0.0, 0.0, True)
    hi = max(pL, pR, 1e-300) * 2.0 + 1e-300
    while g(hi) < 0:
        hi *= 4.0
        if hi > 1e300:
            raise ArithmeticError("exact Riemann solver: no star pressure bracket")
    from scipy.optimize import brentq  # here: a run needing no Riemann solution loads no scipy
    ps = brentq(g, 0.0, hi, xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps, maxiter=500)
    us = 0.5 * (uL + uR) + 0.5 * (_f(ps, rhoR, pR, gR) - _f(ps, rhoL, pL, gL))
    return RiemannSolution(*args, ps, us, False)


def cell_average(sol: RiemannSolution, edges, x0: float, t: float, sub: int = 16):
    """Cell averages of (rho, u, p) over cells with the given edges (exact field sub-sampled),
    the fair thing to compare a finite-volume density against."""
    edges = np.asarray(edges, float)
    a, b = edges[:-1], edges[1:]
    pts = a[:, None] + (np.arange(sub) + 0.5)[None, :] / sub * (b - a)[:, None]
    r, u, p, _ = sol.sample((pts.ravel() - x0) / t)
    n = len(a)
    return (r.reshape(n, sub).mean(1), u.reshape(n, sub).mean(1), p.reshape(n, sub).mean(1))
