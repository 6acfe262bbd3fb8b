"""Seed problem 1: a cross of dense material carried diagonally through light material, P = 0.

0 < x, y < 12, 60 x 60, u = (1, 1) everywhere, t = 7.08; material "light" rho 1, e 0; material
"cross" rho 10, e 0 (one particle per cell under the particle methods). Project choices where the
paper is silent: the cross is the union of two arms 4 x 1.6 centred at (2.6, 2.6), bounding box
[0.6, 4.6]^2 (grid-aligned at 60 x 60), so it is inside the box at t = 0 and at t = 7.08 (then
[7.68, 11.68]^2); light material flows in on the left and bottom, out on the right and top.
No gas dynamics (inferred: P = 0 and a uniform velocity). Errors: L1 of density and of the
cross's volume fraction against the exact field (the initial one shifted by u t, cell-averaged).
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Effects, Everywhere, Grid, IdealGas, Material,
                  Numerics, Param, Particles, Rect, Region, Scene)
from mmpc.params import GAS_DYNAMICS, cells, control_params, ppc

PARAMS = {
    **cells(60, 60),
    **control_params(7.08, 4, t_end_hi=7.3),
    "gas_dynamics": GAS_DYNAMICS,
    "ppc": ppc(1, "the cross"),
}
METHOD = "mpm"
U = (1.0, 1.0)
RHO_LIGHT, RHO_CROSS = 1.0, 10.0
CENTRE, HALF_LEN, HALF_W = 2.6, 2.0, 0.8


def arms(shift=0.0):
    c = CENTRE + shift
    return (Rect(c - HALF_LEN, c + HALF_LEN, c - HALF_W, c + HALF_W),
            Rect(c - HALF_W, c + HALF_W, c - HALF_LEN, c + HALF_LEN))


def scene(p):
    inflow = Boundary("inflow", material="light", rho=RHO_LIGHT, e=0.0, velocity=U)
    return Scene(
        name="cross", grid=Grid(0.0, 12.0, 0.0, 12.0, p.nx, p.ny),
        materials=[Material("light", IdealGas(1.4)), Material("cross", IdealGas(1.4))],
        regions=[Region(Everywhere(), "light", RHO_LIGHT, 0.0, velocity=U)]
        + [Region(a, "cross", RHO_CROSS, 0.0, velocity=U) for a in arms()],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left=inflow, bottom=inflow, right="outflow", top="outflow"),
        numerics=Numerics(remap_order=p.remap_order),
        effects=Effects(gas_dynamics={"auto": None, "on": True, "off": False}[p.gas_dynamics]),
        particles=Particles(method=METHOD, materials=("cross",), ppc=p.ppc),
    )


def exact_fraction(geom, t):
    """The cross's volume fraction, shifted by u t: the arms painted exactly (as at t = 0)."""
    from mmpc.analysis import fractions
    h, v = arms(U[0] * t)
    fh = fractions(h, geom)
    fv = fractions(v, geom)
    c = CENTRE + U[0] * t
    fc = fractions(Rect(c - HALF_W, c + HALF_W, c - HALF_W, c + HALF_W), geom)
    return fh + fv - fc  # union = sum - intersection (the central square)


def analyse(state, scene):
    g = state.geom
    f = exact_fraction(g, state.t)
    exact = RHO_LIGHT + (RHO_CROSS - RHO_LIGHT) * f
    rho = state.rho[g.interior]
    area = g.vol[g.interior]
    vf = state.vf[(1,) + g.interior]
    return {"errors": {
        "L1_density": float(np.sum(np.abs(rho - exact) * area) / area.sum()),
        "L1_vf": float(np.sum(np.abs(vf - f) * area) / np.sum(f * area)),
        "density_min": float(rho.min()), "density_max": float(rho.max()),
    }}
