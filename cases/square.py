"""A square of heavy gas carried diagonally through light gas in pressure equilibrium.

0 < x, y < 12, 60 x 60, u = (1, 1), P = 1 everywhere; heavy (rho 10, gamma 5/3) in the square
[1, 4]^2, light (rho 1, gamma 1.4) elsewhere; t = 7.08 (the square crosses 35 cells along each
axis). Inflow of light gas left and bottom, outflow right and top. Gas dynamics runs (P != 0):
the test is that the interface stays a thin band of mixed cells and that velocity and pressure
stay uniform (no spurious pressure oscillation at the contact).
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material,
                  Numerics, Param, Particles, Rect, Region, Scene)
from mmpc.params import cells, control_params, ppc

PARAMS = {
    **cells(60, 60),
    **control_params(7.08, 4, t_end_hi=7.9),
    "ratio": Param(10.0, "heavy / light density", lo=1e-6, hi=1e8),
    "ppc": ppc(1, "the heavy square"),
}
METHOD = "grid"
U, P = (1.0, 1.0), 1.0
SQUARE = (1.0, 4.0)
HEAVY, LIGHT = (10.0, 5.0 / 3.0), (1.0, 1.4)


def e_of(rho, gamma):
    return P / ((gamma - 1.0) * rho)


def scene(p):
    heavy = (p.ratio * LIGHT[0], HEAVY[1])
    inflow = Boundary("inflow", material="light", rho=LIGHT[0], e=e_of(*LIGHT), velocity=U)
    a, b = SQUARE
    return Scene(
        name="square", grid=Grid(0.0, 12.0, 0.0, 12.0, p.nx, p.ny),
        materials=[Material("light", IdealGas(LIGHT[1])), Material("heavy", IdealGas(HEAVY[1]))],
        regions=[Region(Everywhere(), "light", LIGHT[0], e_of(*LIGHT), velocity=U),
                 Region(Rect(a, b, a, b), "heavy", heavy[0], e_of(*heavy), velocity=U)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left=inflow, bottom=inflow, right="outflow", top="outflow"),
        numerics=Numerics(remap_order=p.remap_order),
        particles=Particles(method=METHOD, materials=("heavy",), ppc=p.ppc),
    )


def analyse(state, scene):
    from mmpc.analysis import cell_pressure, fractions
    g = state.geom
    a, b = SQUARE
    s = U[0] * state.t
    exact = fractions(Rect(a + s, b + s, a + s, b + s), g)
    vf = state.vf[(1,) + g.interior]
    mixed = int(np.sum((vf > 1e-12) & (vf < 1 - 1e-12)))
    perimeter_cells = 4 * (b - a) / scene.grid.dx
    N = g.interior_nodes
    return {"errors": {
        "L1_vf": float(np.mean(np.abs(vf - exact)) * vf.size / exact.sum()),
        "mixed_cells": mixed,
        "mixed_cells_per_interface_cell": mixed / perimeter_cells,
        "velocity_deviation": float(max(np.abs(state.ux[N] - U[0]).max(),
                                        np.abs(state.uy[N] - U[1]).max())),
        "pressure_deviation": float(np.abs(cell_pressure(state, scene) - P).max()),
    }}
