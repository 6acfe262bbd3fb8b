"""The standard deformation test (LeVeque 1996; Rider & Kothe 1998): a disc of dye stretched
into a thin filament by a reversing vortex and brought back (pure advection, no forces).

The unit box, the disc r < 0.15 centred at (0.5, 0.75) on particles ("dye", rho 2) in "water"
(rho 1); the stream function psi = sin^2(pi x) sin^2(pi y) / pi times cos(pi t / T), so
u = sin^2(pi x) sin(2 pi y) cos(pi t / T), v = -sin^2(pi y) sin(2 pi x) cos(pi t / T): at t = T
the flow has undone itself and the exact field is the initial disc. The field is evaluated at
each step's middle; the step's Courant limit is taken from its largest speed over the run
(t = 0). Walls all round (the velocity vanishes there). Errors at t = T against the initial
fractions: E = sum |f - f0| / sum f0, and sum |f - f0| dA as Rider & Kothe tabulate it
(their PLIC, T = 8: 4.78e-2 / 6.96e-3 / 1.44e-3 at 32^2 / 64^2 / 128^2).
"""
import numpy as np

from mmpc import (Boundaries, Circle, Control, Effects, Everywhere, Grid, IdealGas, Material,
                  Param, Particles, Region, Scene)
from mmpc.params import cells, control_params, ppc

PARAMS = {
    **cells(64, 64, x="cells per side", y="cells per side"),
    "period": Param(2.0, "T: the flow reverses at T / 2 and the disc is back at T",
                    lo=0.0, lo_open=True),
    **control_params(None, 4, remap_order=False),
    "ppc": ppc(4, "the dye"),
}
METHOD = "mpm"
CENTRE, RADIUS = (0.5, 0.75), 0.15
RIDER_KOTHE_T8 = {32: 4.78e-2, 64: 6.96e-3, 128: 1.44e-3}  # PLIC, sum |f - f0| dA


def velocity_field(period):
    def velocity(x, y, t):
        c = np.cos(np.pi * t / period)
        return (np.sin(np.pi * x) ** 2 * np.sin(2 * np.pi * y) * c,
                -np.sin(np.pi * y) ** 2 * np.sin(2 * np.pi * x) * c)
    return velocity


def scene(p):
    u = velocity_field(p.period)
    return Scene(
        name="deform", grid=Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.ny),
        materials=[Material("water", IdealGas(1.4)), Material("dye", IdealGas(1.4))],
        regions=[Region(Everywhere(), "water", 1.0, 0.0, velocity=u),
                 Region(Circle(*CENTRE, RADIUS), "dye", 2.0, 0.0, velocity=u)],
        control=Control(t_end=p.period, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries("wall", "wall", "wall", "wall"),
        effects=Effects(gas_dynamics=False),
        particles=Particles(method=METHOD, materials=("dye",), ppc=p.ppc),
    )


def analyse(state, scene):
    from mmpc.analysis import fractions
    g = state.geom
    f0 = fractions(Circle(*CENTRE, RADIUS), g, 16)
    f = state.vf[(1,) + g.interior]
    area = g.vol[g.interior]
    err = float(np.sum(np.abs(f - f0) * area))
    return {"errors": {"E_vf": err / float(np.sum(f0 * area)), "L1_vf_area": err},
            "diagnostics": {"rider_kothe_plic_T8": RIDER_KOTHE_T8.get(g.nx)}}
