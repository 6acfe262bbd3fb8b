"""The PPM remap (remap_order = 3; docs/method.md, "PPM remap"): third-order
advection of smooth profiles, Sod's tube and its contact against the van Leer remap,
conservation with several materials, planar and r-z."""
import numpy as np
import pytest
from scipy.special import erf, erfc

from helpers import run_case
from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material, Numerics,
                  Region, Scene)
from mmpc.checks import invariants
from mmpc.solver import Solver
from mmpc.state import State

GX, GW = np.polynomial.legendre.leggauss(6)


def averages(f, xn, yn, radial=False):
    """Cell averages of f(x, y) on the cells between the nodes xn, yn (6 x 6 Gauss points: the
    quadrature error, ~(dx/w)^12, is far below the schemes'); in r-z weighted by the radius y."""
    px = 0.5 * (xn[:-1] + xn[1:])[:, None] + 0.5 * np.diff(xn)[:, None] * GX
    py = 0.5 * (yn[:-1] + yn[1:])[:, None] + 0.5 * np.diff(yn)[:, None] * GX
    wy = GW[None, :] * (py if radial else 1.0)
    v = f(px[None, :, None, :], py[:, None, :, None])
    return (np.einsum("kiab,ka,b->ki", v, wy, GW)
            / np.einsum("ka,b->k", wy, GW)[:, None])


def advect(profile, n, order, u, t_end, two_d, geometry="planar"):
    """Pure advection (P = 0: a frozen uniform velocity u) of the cell averages of profile over
    [0, 1] (a strip one cell high unless two_d), inflow of rho = 1 upwind; the L1 error
    against the exact averages, shifted by u t, and the final state."""
    ny = n if two_d else 1
    inflow = Boundary("inflow", rho=1.0, e=0.0, velocity=u)
    bnd = dict(left=inflow, right="outflow", bottom=inflow if two_d else "wall",
               top="outflow" if two_d else "wall")
    y0 = 0.5 if geometry == "axisymmetric" else 0.0
    sc = Scene(name="ppm_advection", grid=Grid(0.0, 1.0, y0, y0 + ny / n, n, ny, geometry),
               materials=[Material("gas", IdealGas(1.4))],
               regions=[Region(Everywhere(), "gas", 1.0, 0.0, velocity=u)],
               control=Control(t_end=t_end, cfl=0.5, outputs=1),
               boundaries=Boundaries(**bnd), numerics=Numerics(remap_order=order))
    s = State(sc)
    g = s.geom
    radial = geometry == "axisymmetric"
    s.rho[...] = averages(profile, g.xn, g.yn, radial)
    h = Solver(sc, s)
    assert not h.gas  # no pressure, no forces: the velocity stays frozen
    while s.t < t_end:
        h.step(h.choose_dt(t_end))
        invariants(h)
    exact = averages(lambda x, y: profile(x - u[0] * s.t, y - u[1] * s.t), g.xn, g.yn,
                     radial)[g.interior]
    vol = g.vol[g.interior]
    return float(np.sum(np.abs(s.rho[g.interior] - exact) * vol) / vol.sum()), s


# A plateau of density 2 in 1 with smooth (erf) flanks of width W: no extremum but the flat top,
# so that the limiters of both schemes are idle and their own order shows (at a smooth extremum
# Colella and Woodward's constraint flattens the parabola, as the van Leer limiter does, and
# both converge at ~2.3 in L1; docs/verification.md). The tails are below 1e-16 at the inflow.
W = 0.045


def plateau_1d(x, y):
    return 1.0 + 0.5 * (erf((x - 0.25) / W) - erf((x - 0.5) / W)) + 0.0 * y


def plateau_2d(x, y, r0=0.2):
    # a disc of radius r0 at (0.3, 0.3); erfc of (r^2 - r0^2) keeps it smooth at the centre
    return 1.0 + 0.5 * erfc(((x - 0.3) ** 2 + (y - 0.3) ** 2 - r0 ** 2) / (2.0 * r0 * W))


def orders(profile, ns, **kw):
    out = {}
    for order in (2, 3):
        e = [advect(profile, n, order, **kw)[0] for n in ns]
        out[order] = (e, [np.log2(a / b) for a, b in zip(e, e[1:])])
        print(f"remap order {order}: L1 {e}, observed orders {out[order][1]}")
    return out


def test_ppm_advection_1d_third_order():
    # PPM is third order in space and, advecting the swept parabola exactly, in time: >= 2.5
    # (the required order, docs/verification.md) leaves room for the pre-asymptotic flanks at 100 cells (W = 4.5 dx).
    # The order-2 remap's limited slope is the third-order upwind-biased one away from extrema
    # (CloverLeaf's (1+sigma, 2-sigma)/6 weights), so in 1D it converges at ~3 too; PPM's
    # fourth-order edge values make its error several times smaller
    o = orders(plateau_1d, (100, 200, 400), u=(1.0, 0.0), t_end=0.3, two_d=False)
    assert min(o[3][1]) >= 2.5
    assert all(p < v for p, v in zip(o[3][0], o[2][0]))


def test_ppm_advection_2d_diagonal_third_order():
    # diagonally across the cells, directionally split (x then y, y then x on alternate
    # steps): PPM still converges at >= 2.5 between 64^2 and 128^2, the order-2 remap at ~2
    o = orders(plateau_2d, (64, 128), u=(1.0, 1.0), t_end=0.35, two_d=True)
    assert o[3][1][0] >= 2.5
    assert o[3][0][-1] < o[2][0][-1]


def test_ppm_axial_advection_rz_is_planar():
    # r-z: the x sweep of each row is the planar one with volumes scaled by the row's radius
    # (PPM works in the volume coordinate), so a profile advected along the axis is the planar
    # result to round-off, row by row
    prof = lambda x, y: plateau_1d(x, 0.0) + 0.0 * y
    _, sp = advect(prof, 50, 3, (1.0, 0.0), 0.3, True)
    _, sr = advect(prof, 50, 3, (1.0, 0.0), 0.3, True, geometry="axisymmetric")
    gp, gr = sp.geom, sr.geom
    assert np.max(np.abs(sp.rho[gp.interior] - sr.rho[gr.interior])) < 1e-13


@pytest.fixture(scope="module")
def sod():
    return {o: run_case("sod", nx=200, remap_order=o, outputs=1) for o in (2, 3)}


def test_sod_ppm_beats_van_leer(sod):
    e = {o: r.summary["errors"]["L1_density"] for o, r in sod.items()}
    print(f"Sod L1(rho) at 200 cells: van Leer {e[2]:.5f}, PPM {e[3]:.5f}")
    # the van Leer figure at 200 cells is 0.0025 (docs/verification.md); the shock and the
    # contact dominate L1 for both, PPM's gain is at the contact and in the fan
    assert e[3] < 0.0025 and e[3] < e[2]
    r = sod[3]
    m = r.summary["materials"][0]
    assert abs(m["mass"] / m["mass0"] - 1) <= 1e-12
    # closed planar box, compatible Lagrangian step, exact kinetic-energy return: round-off
    assert abs(r.summary["total_energy"] / r.summary["total_energy0"] - 1) <= 1e-12


def contact_cells(r):
    """Cells of Sod's tube strictly inside 10-90 % of the contact's density jump, between the
    tail of the fan and the shock."""
    from mmpc.exact import riemann
    sol = riemann(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4)
    s, g = r.state, r.state.geom
    rho, x = s.rho[g.interior][0], g.xc[g.interior[1]]
    hi, lo = (float(sol.sample(np.array([sol.u_star + d]))[0][0]) for d in (-1e-9, 1e-9))
    xc = 0.5 + sol.u_star * s.t
    near = (x > 0.5 * (0.5 + xc)) & (x < 0.5 * (xc + 0.85))
    inner = (rho > lo + 0.1 * (hi - lo)) & (rho < hi - 0.1 * (hi - lo))
    return int(np.sum(near & inner))


def test_sod_contact_sharper_with_ppm(sod):
    c = {o: contact_cells(r) for o, r in sod.items()}
    print(f"Sod contact, cells inside 10-90 % of the jump at 200 cells: {c}")
    # the contact spreads as the remap's diffusion allows: PPM's steeper parabolas (no
    # steepening switch) hold it in fewer cells than the van Leer slopes (measured 2 and 4)
    assert c[3] < c[2]


def test_sod2_contact_and_conservation_with_ppm():
    # two materials: the concentration method keeps the contact a material interface; PPM
    # reconstructs each material's rho and e in the cells that hold it. The contact stays as
    # narrow as with van Leer (one mixed cell), mass of each material and the total energy of
    # the closed planar box to round-off
    r = {o: run_case("sod2", nx=200, remap_order=o, outputs=1, on_step=invariants)
         for o in (2, 3)}
    mixed = {o: x.summary["errors"]["mixed_cells"] for o, x in r.items()}
    print(f"sod2 mixed cells: {mixed}, L1: "
          f"{ {o: x.summary['errors']['L1_density'] for o, x in r.items()} }")
    assert mixed[3] <= mixed[2] <= 2
    s = r[3].summary
    for m in s["materials"]:
        assert abs(m["mass"] / m["mass0"] - 1) <= 1e-12
    assert abs(s["total_energy"] / s["total_energy0"] - 1) <= 1e-12


def test_shell_rz_materials_conserved_with_ppm():
    # r-z, three materials (gas, shell, void), closed: each material's mass to round-off
    r = run_case("shell", method="grid", nx=40, ny=40, t_end=0.2, outputs=1, remap_order=3,
                 on_step=invariants)
    for m in r.summary["materials"]:
        if m["mass0"] > 0:
            assert abs(m["mass"] / m["mass0"] - 1) <= 1e-12


def test_remap_order_3_from_the_command_line():
    from mmpc import cases
    sc = cases.prepare("sod", cases.parse_sets(["remap_order=3"])).scene
    assert sc.numerics.remap_order == 3


def test_sod_ppm_x_and_y_agree_to_round_off():
    # the y sweep is the x sweep transposed (sums may group differently): round-off only
    rx = run_case("sod", nx=200, ny=2, direction="x", remap_order=3, outputs=1)
    ry = run_case("sod", nx=2, ny=200, direction="y", remap_order=3, outputs=1)
    ax = rx.state.rho[rx.state.geom.interior]
    ay = ry.state.rho[ry.state.geom.interior].T
    assert np.max(np.abs(ax - ay)) < 1e-12
    assert rx.summary["steps"] == ry.summary["steps"]


def test_ppm_threads_do_not_change_the_result(monkeypatch):
    # the multi-material sweep runs its lines in blocks on threads; PPM reads only its own
    # line: bit for bit with 1 and 3 threads (3 blocks on 2 cores: uneven cuts)
    runs = []
    for nt in ("1", "3"):
        monkeypatch.setenv("MMPC_THREADS", nt)
        r = run_case("shell", method="grid", nx=40, ny=40, t_end=0.1, outputs=1,
                     remap_order=3)
        runs.append([r.state.rho, r.state.e, r.state.ux, r.state.uy, r.state.vf,
                     r.state.rho_m, r.state.e_m])
    for a, b in zip(*runs):
        assert np.array_equal(a, b)
