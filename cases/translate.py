"""A square of dense gas carried diagonally at uniform velocity with P = 0: pure advection.

0 < x, y < 12, 60 x 60, u = (1, 1), t = 7.08, as seed problem 1; the square [1, 4]^2 has
rho 10 in rho 1 (one material here: the two-material cross replaces it when the multi-material
stage lands). Inflow of the background on the left and bottom, outflow right and top. With zero
pressure and a uniform velocity nothing can make a force: the engine infers that gas dynamics
is off (`--set gas_dynamics=on` forces the full step; the density must agree to round-off).
Error: L1 of density against the exact field, the initial cell averages shifted by u t.
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Effects, Everywhere, Grid, IdealGas, Material,
                  Numerics, Param, Rect, Region, Scene)
from mmpc.params import GAS_DYNAMICS, cells, control_params
from mmpc.analysis import fractions

PARAMS = {
    **cells(60, 60),
    **control_params(7.08, 4, t_end_hi=7.9),
    "gas_dynamics": GAS_DYNAMICS,
}
U = (1.0, 1.0)
SQUARE = (1.0, 4.0)
RHO_IN, RHO_OUT = 10.0, 1.0


def scene(p):
    inflow = Boundary("inflow", rho=RHO_OUT, e=0.0, velocity=U)
    a, b = SQUARE
    return Scene(
        name="translate", grid=Grid(0.0, 12.0, 0.0, 12.0, p.nx, p.ny),
        materials=[Material("gas", IdealGas(1.4))],
        regions=[Region(Everywhere(), "gas", RHO_OUT, 0.0, velocity=U),
                 Region(Rect(a, b, a, b), "gas", RHO_IN, 0.0, velocity=U)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left=inflow, bottom=inflow, right="outflow", top="outflow"),
        numerics=Numerics(remap_order=p.remap_order),
        effects=Effects(gas_dynamics={"auto": None, "on": True, "off": False}[p.gas_dynamics]),
    )


def analyse(state, scene):
    g = state.geom
    a, b = SQUARE
    sx, sy = U[0] * state.t, U[1] * state.t
    f = fractions(Rect(a + sx, b + sx, a + sy, b + sy), g)
    exact = RHO_OUT + (RHO_IN - RHO_OUT) * f
    rho = state.rho[g.interior]
    area = g.vol[g.interior]
    return {"errors": {"L1_density": float(np.sum(np.abs(rho - exact) * area) / area.sum()),
                       "max_overshoot": float(rho.max() - RHO_IN),
                       "max_undershoot": float(RHO_OUT - rho.min())}}
