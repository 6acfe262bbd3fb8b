"""Sod's shock tube on [0, 1] (rho/p 1/1 | 0.125/0.1, gamma 1.4) along x or y, to t = 0.2.

The tube runs along `direction`; its resolution is `nx` (direction=x) or `ny` (direction=y), the
other count is the width of the strip (square cells). Walls at both ends: no wave reaches them by
t = 0.2. Error: L1 of density against the exact Riemann solution, cell-averaged.
"""
import numpy as np

from mmpc import (Boundaries, Control, Everywhere, Grid, HalfPlane, IdealGas, Material, Numerics,
                  Param, Region, Scene)
from mmpc.params import cells, control_params
from mmpc.exact import cell_average, riemann

PARAMS = {
    **cells(200, 2),
    **control_params(0.2, 4),
    "direction": Param("x", "the tube's axis", choices=("x", "y")),
    "problem": Param("sod", "sod, or toro123 (Toro's test 2: two strong rarefactions, near "
                     "vacuum in the middle, t_end 0.15, outflow ends)", choices=("sod", "toro123")),
}
STATES = {"sod": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1)),
          "toro123": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4))}
LEFT, RIGHT = STATES["sod"]
GAMMA = 1.4


def scene(p):
    left, right = STATES[p.problem]
    n, w = (p.nx, p.ny) if p.direction == "x" else (p.ny, p.nx)
    h = 1.0 / n
    if p.direction == "x":
        grid = Grid(0.0, 1.0, 0.0, w * h, p.nx, p.ny)
        left_half = HalfPlane(1.0, 0.0, 0.5)
    else:
        grid = Grid(0.0, w * h, 0.0, 1.0, p.nx, p.ny)
        left_half = HalfPlane(0.0, 1.0, 0.5)
    e = lambda rho, pressure: pressure / ((GAMMA - 1.0) * rho)
    along = (lambda u: (u, 0.0)) if p.direction == "x" else (lambda u: (0.0, u))
    end = "wall" if p.problem == "sod" else "outflow"
    ends = dict(left=end, right=end, bottom="wall", top="wall") if p.direction == "x" else \
        dict(left="wall", right="wall", bottom=end, top=end)
    return Scene(
        name="sod", grid=grid, materials=[Material("gas", IdealGas(GAMMA))],
        regions=[Region(Everywhere(), "gas", right[0], e(right[0], right[2]),
                        velocity=along(right[1])),
                 Region(left_half, "gas", left[0], e(left[0], left[2]), velocity=along(left[1]))],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(**ends),
        numerics=Numerics(remap_order=p.remap_order),
    )


def profile(state, scene):
    """(cell edges, density) along the tube (the strip's first row or column)."""
    g = state.geom
    rho = state.rho[g.interior]
    mesh = state.mesh_xy  # a pure Lagrangian run: the moved nodes
    if scene.params.get("direction", "x") == "x":
        return (mesh[0][0, :] if mesh else g.xn[g.interior_nodes[1]]), rho[0, :]
    return (mesh[1][:, 0] if mesh else g.yn[g.interior_nodes[0]]), rho[:, 0]


def exact_line(p, x, t):
    """The exact Riemann solution along the tube at time t (point values; `mmpc render` draws
    it)."""
    left, right = STATES[p.problem]
    x = np.asarray(x, float)
    if t <= 0.0:
        rho = np.where(x < 0.5, left[0], right[0])
        pr = np.where(x < 0.5, left[2], right[2])
    else:
        rho, _, pr, _ = riemann(*left, *right, GAMMA).sample((x - 0.5) / t)
    return {"density": rho, "pressure": pr,
            "specific_internal_energy": pr / ((GAMMA - 1.0) * rho)}


def analyse(state, scene):
    edges, rho = profile(state, scene)
    left, right = STATES[scene.params.get("problem", "sod")]
    sol = riemann(*left, *right, GAMMA)
    exact, _, _ = cell_average(sol, edges, 0.5, state.t)
    dx = np.diff(edges)
    return {"errors": {"L1_density": float(np.sum(np.abs(rho - exact) * dx))}}
