"""Seed problem 3: point explosion in r-z (spherical), 0 < x, r < 20, ideal gas gamma 1.4, t = 100.

Material "hot" (0) in the sphere r < 0.1 at the origin: rho 1, e 1; material "ambient" (1)
elsewhere: rho 1, e 0 (P = 0); four particles per cell under the particle methods. Project
choices where the paper is silent: 200 x 200 cells (dx = 0.1), a symmetry plane at x = 0 (the
half-space x > 0 is computed, so the sphere's full energy is twice the domain's), the axis at
r = 0, outflow at x = 20 and r = 20 (never reached: the shock is at r ~ 2.2 by t = 100). The hot
sphere's volume fractions are sub-sampled, so its energy is exact up to that sampling.
Errors: shock radius against exact Sedov (median over polar angle of the density peak's radius;
the half-maximum crossing is reported beside it), its spread over angle, and the L1 of rho(r)
over the cells inside 1.2 R.
"""
import numpy as np

from mmpc import (Boundaries, Circle, Control, Everywhere, Grid, IdealGas, Material, Numerics,
                  Param, Particles, Region, Scene)
from mmpc.params import cells, control_params, ppc
from mmpc.exact import Sedov

PARAMS = {
    **cells(200, 200, x="cells along x (the axis)", y="cells along r"),
    **control_params(100.0, 10),
    "size": Param(20.0, "box side (it must hold the hot sphere r = 0.1)", lo=0.2, hi=1e4),
    "materials": Param(2, "2: hot sphere and ambient; 1: one material painted twice",
                       choices=(1, 2)),
    "ppc": ppc(4, "both materials"),
    "ambient_energy": Param(0.0, "ambient internal energy as a fraction of the blast's",
                            lo=0.0, hi=1.0),
}
METHOD = "mpm"
GAMMA = 1.4
R_HOT, E_HOT, RHO = 0.1, 1.0, 1.0


def scene(p):
    hot, amb = ("hot", "ambient") if p.materials == 2 else ("gas", "gas")
    mats = [Material(hot, IdealGas(GAMMA))]
    if p.materials == 2:
        mats.append(Material(amb, IdealGas(GAMMA)))
    return Scene(
        name="blast", grid=Grid(0.0, p.size, 0.0, p.size, p.nx, p.ny, "axisymmetric"),
        materials=mats,
        # ambient e so that its total energy is `ambient_energy` x the blast's (volumes per
        # radian: the hot hemisphere r^3 / 3, the box size^3 / 2)
        regions=[Region(Everywhere(), amb, RHO,
                        p.ambient_energy * E_HOT * (R_HOT ** 3 / 3.0) / (p.size ** 3 / 2.0)),
                 Region(Circle(0.0, 0.0, R_HOT), hot, RHO, E_HOT)],
        control=Control(t_end=p.t_end, cfl=p.cfl, outputs=p.outputs),
        boundaries=Boundaries(left="symmetry", right="outflow", bottom="axis", top="outflow"),
        numerics=Numerics(remap_order=p.remap_order),
        particles=Particles(method=METHOD, materials=tuple(m.name for m in mats), ppc=p.ppc),
    )


def exact(scene):
    """Sedov with the energy as painted at t = 0: whole-space energy = 2 (the mirror half-space)
    x 2 pi (volumes are per radian) x the domain's."""
    from mmpc.analysis import initial_state
    s0 = initial_state(scene)
    return Sedov(E=4.0 * np.pi * (s0.internal_energy() + s0.kinetic_energy()), rho0=RHO,
                 gamma=GAMMA, nu=3)


def radial_cells(state):
    g = state.geom
    X, Y = np.meshgrid(g.xc[g.interior[1]], g.yc[g.interior[0]])
    return np.hypot(X, Y), np.arctan2(Y, X), state.rho[g.interior]


def shock_radii(state, nbins=18, how="peak"):
    """Shock radius per polar-angle bin (0 to 90 degrees).

    how="peak": radius of the densest cell of the bin. The exact density peaks at the shock, so
    this is its discrete counterpart; a smeared front puts it up to half a front width behind.
    how="half": the outermost radius where rho crosses halfway between ambient and the bin's
    peak; a smeared front puts it ahead. The two bracket the shock; both are reported.
    """
    r, th, rho = radial_cells(state)
    edges = np.linspace(0.0, np.pi / 2, nbins + 1)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (th >= a) & (th < b)
        rr, dd = r[sel], rho[sel]
        if how == "peak":
            out.append(rr[np.argmax(dd)])
            continue
        o = np.argsort(rr)
        rr, dd = rr[o], dd[o]
        lev = RHO + 0.5 * (dd.max() - RHO)
        j = np.nonzero(dd >= lev)[0]
        if len(j) == 0 or j[-1] + 1 >= len(rr):
            out.append(np.nan)
            continue
        j = j[-1]
        f = (dd[j] - lev) / (dd[j] - dd[j + 1])
        out.append(rr[j] + f * (rr[j + 1] - rr[j]))
    return np.array(out)


def analyse(state, scene):
    sed = exact(scene)
    R = sed.shock_radius(state.t)
    radii = shock_radii(state, how="peak")
    half = shock_radii(state, how="half")
    r, _, rho = radial_cells(state)
    inside = r < 1.2 * R
    rho_ex, _, _ = sed.profile(r[inside], state.t)
    Rm = float(np.nanmedian(radii))
    return {
        "errors": {
            "shock_radius": Rm, "shock_radius_exact": float(R),
            "shock_radius_rel_error": float(Rm / R - 1.0),
            "shock_radius_spread": float((np.nanmax(radii) - np.nanmin(radii)) / R),
            "shock_radius_half_max": float(np.nanmedian(half)),
            "shock_radius_half_max_spread": float((np.nanmax(half) - np.nanmin(half)) / R),
            "L1_density_radial": float(np.mean(np.abs(rho[inside] - rho_ex))),
        },
        "diagnostics": {"peak_density": float(rho.max()), "exact_peak_density": 6.0},
    }


def peak_pressures(result, lo=0.3, hi=0.9):
    """History check (docs/verification.md, "Lagrangian history on particles"): for the
    particles whose initial radius r0 lies in [lo, hi] of the final shock radius, r0, the
    exact post-shock pressure p_s(r0) = 8 E / (25 (g+1) alpha r0^3) and the history variables
    they carry (peak_pressure, peak_cell_pressure if declared). Needs history origin_x,
    origin_y and peak_pressure."""
    P = result.solver.part
    H = {k: P.h[v, :P.n] for v, k in enumerate(P.history)}
    sed = exact(result.solver.scene)
    R = sed.shock_radius(result.state.t)
    r0 = np.hypot(H["origin_x"], H["origin_y"])
    sel = (r0 > lo * R) & (r0 < hi * R)
    out = {"r0": r0[sel], "p_s": sed.post_shock_pressure_at(r0[sel]), "R": float(R)}
    for k in ("peak_pressure", "peak_cell_pressure"):
        if k in H:
            out[k] = H[k][sel]
    return out
