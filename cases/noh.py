"""Noh's implosion: gamma 5/3, rho 1, e 0, unit speed towards the origin (planar: the wall x = 0).

geometry=planar: 0 < x < 1, a strip of ny cells, inflow of the undisturbed state at x = 1.
geometry=cylindrical: the quarter plane [0, 1]^2 (planar geometry), symmetry planes x = 0 and
y = 0, zero-gradient outer sides.
geometry=axisymmetric: spherical implosion in r-z on [0, 1]^2, symmetry plane x = 0, the axis,
zero-gradient outer sides (their disturbance moves inwards at speed 1 through the cold gas and
has not reached the shock, r = 0.2, by t = 0.6).
Errors: post-shock density (exact 4 planar, 64 spherical) over the shocked region away from the
wall-heating zone, and the shock position.
"""
import numpy as np

from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material, Numerics,
                  Param, Region, Scene)
from mmpc.params import cells, control_params
from mmpc.exact import Noh

PARAMS = {
    **cells(100, 2, y="cells along y (planar strip; axisymmetric uses nx)"),
    **control_params(0.6, 4),
    "geometry": Param("planar", "planar (1D strip), cylindrical (planar 2D, radial) or "
                      "axisymmetric (spherical)",
                      choices=("planar", "cylindrical", "axisymmetric")),
}
GAMMA = 5.0 / 3.0


def scene(p):
    if p.geometry == "planar":
        h = 1.0 / p.nx
        return Scene(
            name="noh", grid=Grid(0.0, 1.0, 0.0, p.ny * h, p.nx, p.ny),
            materials=[Material("gas", IdealGas(GAMMA))],
            regions=[Region(Everywhere(), "gas", 1.0, 0.0, velocity=(-1.0, 0.0))],
            control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
            boundaries=Boundaries(left="wall", bottom="wall", top="wall",
                                  right=Boundary("inflow", rho=1.0, e=0.0, velocity=(-1.0, 0.0))),
            numerics=Numerics(remap_order=p.remap_order))

    def radial_in(x, y):
        r = np.maximum(np.hypot(x, y), 1e-300)
        return -x / r, -y / r

    if p.geometry == "cylindrical":
        return Scene(
            name="noh", grid=Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.nx),
            materials=[Material("gas", IdealGas(GAMMA))],
            regions=[Region(Everywhere(), "gas", 1.0, 0.0, velocity=radial_in)],
            control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
            boundaries=Boundaries(left="symmetry", right="outflow", bottom="symmetry",
                                  top="outflow"),
            numerics=Numerics(remap_order=p.remap_order))
    return Scene(
        name="noh", grid=Grid(0.0, 1.0, 0.0, 1.0, p.nx, p.nx, "axisymmetric"),
        materials=[Material("gas", IdealGas(GAMMA))],
        regions=[Region(Everywhere(), "gas", 1.0, 0.0, velocity=radial_in)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left="symmetry", right="outflow", bottom="axis", top="outflow"),
        numerics=Numerics(remap_order=p.remap_order))


def analyse(state, scene):
    g = state.geom
    geo = scene.params.get("geometry", "planar")
    planar = geo == "planar"
    ex = Noh(gamma=GAMMA, nu={"planar": 1, "cylindrical": 2, "axisymmetric": 3}[geo])
    rs = ex.shock_speed * state.t
    if planar:
        r = g.xc[g.interior[1]]
        rho = state.rho[g.interior].mean(axis=0)
    else:
        X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])
        r = np.hypot(X, Y).ravel()
        rho = state.rho[g.interior].ravel()
    plateau = (r > 0.25 * rs) & (r < 0.75 * rs)  # clear of wall heating and of the shock
    rho_ex, _, _ = ex.profile(r, state.t)
    dr = 1.0 / scene.grid.nx
    return {"errors": {
        "post_shock_density": float(rho[plateau].mean()),
        "post_shock_density_exact": ex.post_shock_density,
        "L1_density": float(np.mean(np.abs(rho - rho_ex)) if not planar else
                            np.sum(np.abs(rho - rho_ex)) * dr),
    }}
