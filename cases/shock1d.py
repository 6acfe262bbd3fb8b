"""Seed problem 2: a steady shock (rho 2, e 2, P 8, u 2 behind it) running into cold gas (gamma 3).

0 < x < 50, 0 < y < 4, 100 x 4 cells, t = 10; the exact shock is at x = 40 (speed 4).
Project choices: the driving state enters through an inflow boundary on the left (rho 2, e 2,
u 2; under the particle methods it becomes particles as it enters), the shock starts at x = 0; outflow on the right (never reached), walls top and bottom.
Errors: L1 of density against the exact solution, the shock position (where rho crosses 1.5).
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material, Numerics,
                  Param, Particles, Region, Scene)
from mmpc.params import cells, control_params, ppc

PARAMS = {
    **cells(100, 4),
    **control_params(10.0, 10),
    "ppc": ppc(4),
}
METHOD = "mpm"
GAMMA = 3.0
SHOCK_SPEED = 4.0  # (rho2 u2) / (rho2 - rho1) = 4 / 1


def scene(p):
    return Scene(
        name="shock1d", grid=Grid(0.0, 50.0, 0.0, 4.0, p.nx, p.ny),
        materials=[Material("gas", IdealGas(GAMMA))],
        regions=[Region(Everywhere(), "gas", 1.0, 0.0)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left=Boundary("inflow", rho=2.0, e=2.0, velocity=(2.0, 0.0)),
                              right=Boundary("outflow"), bottom="wall", top="wall"),
        numerics=Numerics(remap_order=p.remap_order),
        particles=Particles(method=METHOD, materials=("gas",), ppc=p.ppc),
    )


def shock_position(x_centres, rho, level=1.5):
    """Last crossing of `level` by the density profile, linearly interpolated."""
    above = np.nonzero(rho >= level)[0]
    if len(above) == 0:
        return float("nan")
    j = above[-1]
    if j + 1 >= len(rho):
        return float(x_centres[-1])
    f = (rho[j] - level) / (rho[j] - rho[j + 1])
    return float(x_centres[j] + f * (x_centres[j + 1] - x_centres[j]))


def exact_line(p, x, t):
    """The exact solution along x at time t (point values; `mmpc render` draws it): the driving
    state behind the shock at x = 4 t, the cold gas at rest ahead."""
    behind = np.asarray(x, float) < SHOCK_SPEED * t
    return {"density": np.where(behind, 2.0, 1.0),
            "pressure": np.where(behind, (GAMMA - 1.0) * 2.0 * 2.0, 0.0),
            "specific_internal_energy": np.where(behind, 2.0, 0.0)}


def analyse(state, scene):
    g = state.geom
    rho = state.rho[g.interior].mean(axis=0)
    xc = g.xc[g.interior[1]]
    xs = SHOCK_SPEED * state.t
    edges = g.xn[g.interior_nodes[1]]
    # exact cell averages: 2 behind the shock, 1 ahead; the shock cell is split
    exact = 1.0 + np.clip((xs - edges[:-1]) / np.diff(edges), 0.0, 1.0)
    behind = xc < xs - 3.0  # the plateau, three length units clear of the shock
    return {
        "errors": {
            "L1_density": float(np.sum(np.abs(rho - exact) * np.diff(edges))),
            "shock_position": shock_position(xc, rho),
            "shock_position_exact": xs,
            "post_shock_density_mean": float(rho[behind & (xc > 2.0)].mean()),
            "post_shock_oscillation": float(np.ptp(rho[behind & (xc > 2.0)])),
        }
    }
