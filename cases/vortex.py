"""A particle storm: a disc of dye in a frozen solid-body rotation (pure advection, no forces).

The unit box, the disc r < 0.15 centred at (0.5, 0.75) on particles ("dye", rho 2) in "water"
(rho 1), velocity u = 2 pi (0.5 - y, x - 0.5) frozen (gas dynamics off by the scene), so the
dye's particles are split at every face of every step and merged again. Walls all round (the
rotation runs along them). One revolution takes t = 1. Errors (analyse): E = sum |f - f0| /
sum f0 against the disc turned to time t, and the lag of the dye's centroid behind the rotation
(the measures of docs/verification.md, "Particle transport in 2D").
"""
import numpy as np

from mmpc import (Boundaries, Circle, Control, Effects, Everywhere, Grid, IdealGas, Material,
                  Param, Particles, Region, Scene)
from mmpc.params import cells, control_params, ppc

PARAMS = {
    **cells(40, 40, x="cells per side", y="cells per side"),
    **control_params(1.0, 4, t_end_help="end time (1 = one revolution)", remap_order=False),
    "ppc": ppc(4, "the dye"),
}
METHOD = "mpm"


def rotation(x, y):
    return 2 * np.pi * (0.5 - y), 2 * np.pi * (x - 0.5)


def scene(p):
    return Scene(
        name="vortex", grid=Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.ny),
        materials=[Material("water", IdealGas(1.4)), Material("dye", IdealGas(1.4))],
        regions=[Region(Everywhere(), "water", 1.0, 0.0, velocity=rotation),
                 Region(Circle(0.5, 0.75, 0.15), "dye", 2.0, 0.0, velocity=rotation)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries("wall", "wall", "wall", "wall"),
        effects=Effects(gas_dynamics=False),
        particles=Particles(method=METHOD, materials=("dye",), ppc=p.ppc),
    )


def analyse(state, scene):
    """E = sum |f - f0| / sum f0 against the initial disc turned by the rotation to time t
    (exactly itself after whole revolutions: the measure is meant for t = 1, 2, ...), and the
    lag of the dye's volume centroid behind the rotation's angle 2 pi t (radians, > 0: behind)."""
    from mmpc.analysis import fractions
    g = state.geom
    t = state.t
    a = 2 * np.pi * t
    cx = 0.5 + 0.25 * (-np.sin(a))
    cy = 0.5 + 0.25 * np.cos(a)
    f0 = fractions(Circle(cx, cy, 0.15), g, 16)
    f = state.vf[(1,) + g.interior]
    X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])

    def angle(w):
        return np.arctan2(np.sum(w * (Y - 0.5)), np.sum(w * (X - 0.5)))

    lag = (angle(f0) - angle(f) + np.pi) % (2 * np.pi) - np.pi
    return {"errors": {"E_vf": float(np.sum(np.abs(f - f0)) / np.sum(f0)),
                       "centroid_lag": float(lag)}}
