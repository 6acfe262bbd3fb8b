"""Seed problem 4: a dense spherical shell (three-term EOS) converging on light gas, void outside.

r-z with Ox the axis; R1 = 0.8, R2 = 1, box side L = 1.1, 110 x 110 cells. Region 1 (r < R1):
ideal gas gamma 5/3, rho 0.01, e 0, at rest; region 2 (R1 < r < R2, the shell): rho 10, e 0,
radial velocity -1, three-term EOS rho0 10, c0 4, n 5, gamma 2; region 3 (r > R2): void, so P = 0
at R2. Particles (particle methods): one per cell, at most four. Project choices: a symmetry
plane at x = 0, the axis at r = 0, walls at x = L and r = L (only void touches them), t_end 0.45
(past the peak compression, ~0.37). Diagnostics: the mean gas density (gas mass / gas volume),
its maximum over time and when; the paper: 16.49 at t = 0.369 (grid), 16.03 at 0.368 (MPM),
~25 converged (1D reference).
"""
import numpy as np

from mmpc import (Annulus, Boundaries, Circle, Control, Everywhere, Grid, IdealGas, Material,
                  Numerics, Param, Particles, Region, Scene, ThreeTerm, Void)
from mmpc.params import cells, control_params, ppc

PARAMS = {
    **cells(110, 110, x="cells along x (the axis)", y="cells along r"),
    **control_params(0.45, 9),
    "ppc": ppc(1, "the gas and the shell"),
    "max_per_cell": Param(4, "merge above this many particles per cell", lo=1),
}
METHOD = "mpm"
R1, R2, L = 0.8, 1.0, 1.1


def inward(x, y):
    r = np.maximum(np.hypot(x, y), 1e-300)
    return -x / r, -y / r


def scene(p):
    return Scene(
        name="shell", grid=Grid(0.0, L, 0.0, L, p.nx, p.ny, "axisymmetric"),
        materials=[Material("gas", IdealGas(5.0 / 3.0)),
                   Material("shell", ThreeTerm(rho0=10.0, c0=4.0, n=5.0, gamma=2.0)),
                   Material("void", Void())],
        regions=[Region(Everywhere(), "void", 0.0, 0.0),
                 Region(Annulus(0.0, 0.0, R1, R2), "shell", 10.0, 0.0, velocity=inward),
                 Region(Circle(0.0, 0.0, R1), "gas", 0.01, 0.0)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left="symmetry", right="wall", bottom="axis", top="wall"),
        numerics=Numerics(remap_order=p.remap_order),
        particles=Particles(method=METHOD, materials=("gas", "shell"), ppc=p.ppc,
                            max_per_cell=p.max_per_cell),
    )


class MeanGasDensity:
    """Gas mass / gas volume after every step; its maximum and the time of it."""

    def __init__(self):
        self.best, self.t_best = -1.0, 0.0
        self.history = []

    def __call__(self, solver):
        s = solver.state
        g = s.geom
        I = (0,) + g.interior
        vg = s.vf[I] * g.vol[g.interior]
        mean = float(np.sum(vg * s.rho_m[I]) / np.sum(vg))
        self.history.append((s.t, mean))
        if mean > self.best:
            self.best, self.t_best = mean, s.t

    def diagnostics(self):
        return {"max_mean_gas_density": self.best, "t_max_mean_gas_density": self.t_best,
                "paper_grid": {"max_mean_gas_density": 16.49, "t": 0.369},
                "paper_mpm": {"max_mean_gas_density": 16.03, "t": 0.368},
                "paper_converged_1d": 25.0}


def monitor():
    return MeanGasDensity()
