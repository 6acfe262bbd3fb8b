"""Two-material Sod tube: gamma 1.4 (rho/p 1/1) on the left, gamma 5/3 (0.125/0.1) on the right.

As `sod` (along x, walls at both ends, t = 0.2), with the diaphragm a material interface:
the contact must stay a material boundary one or two cells wide. Errors: L1 of density against
the exact Riemann solution with a different gamma on each side, and the width of the mixed zone.
"""
import numpy as np

from mmpc import (Boundaries, Control, Everywhere, Grid, HalfPlane, IdealGas, Material,
                  Numerics, Param, Region, Scene)
from mmpc.params import cells, control_params
from mmpc.exact import cell_average, riemann

PARAMS = {
    **cells(200, 2),
    **control_params(0.2, 4),
}
LEFT, GL = (1.0, 0.0, 1.0), 1.4
RIGHT, GR = (0.125, 0.0, 0.1), 5.0 / 3.0


def scene(p):
    h = 1.0 / p.nx
    return Scene(
        name="sod2", grid=Grid(0.0, 1.0, 0.0, p.ny * h, p.nx, p.ny),
        materials=[Material("driver", IdealGas(GL)), Material("test", IdealGas(GR))],
        regions=[Region(Everywhere(), "test", RIGHT[0], RIGHT[2] / ((GR - 1) * RIGHT[0])),
                 Region(HalfPlane(1.0, 0.0, 0.5), "driver", LEFT[0],
                        LEFT[2] / ((GL - 1) * LEFT[0]))],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries("wall", "wall", "wall", "wall"),
        numerics=Numerics(remap_order=p.remap_order),
    )


def analyse(state, scene):
    g = state.geom
    mesh = state.mesh_xy  # a pure Lagrangian run: the moved nodes
    edges = mesh[0][0, :] if mesh else g.xn[g.interior_nodes[1]]
    rho = state.rho[g.interior][0]
    sol = riemann(*LEFT, *RIGHT, GL, GR)
    exact, _, _ = cell_average(sol, edges, 0.5, state.t)
    vf = state.vf[(0,) + g.interior][0]
    mixed = int(np.sum((vf > 1e-12) & (vf < 1 - 1e-12)))
    return {"errors": {"L1_density": float(np.sum(np.abs(rho - exact) * np.diff(edges))),
                       "mixed_cells": mixed,
                       "contact_position": float(edges[0] + np.sum(vf * np.diff(edges))),
                       "contact_position_exact": 0.5 + sol.u_star * state.t}}
