"""A heavy slab on particles carried at uniform speed through light grid material (1D, P = 0).

0 < x < 10, nx = 50 cells, one row; the slab [1, 3] (rho 10) in rho 1, u = (1, 0), t = 3.33 (a
shift of 16.65 cells: not a whole number, so faces split particles). `ppc` particles per cell
in a row along x. The monotone particle method (particles as boxes) moves exactly the
face's volume flux of the slab: the slab's volume in every cell equals the exact shifted field
to round-off (docs/method.md, "Particles as boxes").
Errors: the largest deviation of the slab's volume fraction from the exact one; L1 of density.
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material,
                  Param, Particles, Rect, Region, Scene)
from mmpc.params import cells, control_params
from mmpc.analysis import fractions

PARAMS = {
    **cells(50),
    **control_params(3.33, 2, t_end_hi=6.9, remap_order=False),
    "ppc": Param(1, "particles per cell, in a row along x", lo=1, hi=16),
}
METHOD = "mpm"
SLAB = (1.0, 3.0)
U = (1.0, 0.0)


def scene(p):
    h = 10.0 / p.nx
    inflow = Boundary("inflow", material="light", rho=1.0, e=0.0, velocity=U)
    return Scene(
        name="slab", grid=Grid(0.0, 10.0, 0.0, h, p.nx, 1),
        materials=[Material("light", IdealGas(1.4)), Material("heavy", IdealGas(1.4))],
        regions=[Region(Everywhere(), "light", 1.0, 0.0, velocity=U),
                 Region(Rect(SLAB[0], SLAB[1], -1.0, 1.0 + h), "heavy", 10.0, 0.0, velocity=U)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left=inflow, right="outflow", bottom="wall", top="wall"),
        particles=Particles(method=METHOD, materials=("heavy",), ppc=p.ppc, lattice=(p.ppc, 1)),
    )


def analyse(state, scene):
    g = state.geom
    s = U[0] * state.t
    exact = fractions(Rect(SLAB[0] + s, SLAB[1] + s, -1.0, 2.0), g)[0]
    vf = state.vf[(1,) + g.interior][0]
    rho = state.rho[g.interior][0]
    return {"errors": {"max_vf_error": float(np.abs(vf - exact).max()),
                       "L1_density": float(np.mean(np.abs(rho - (1 + 9 * exact))))}}
