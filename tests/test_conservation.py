"""Every material's mass to round-off under every method: closed and open boxes, with and
without gas dynamics, and the cases where it once failed (docs/defects.md). `--check` fails a
run that makes mass."""
import numpy as np
import pytest

from helpers import booked_mass_error, run_case
from mmpc.checks import particle_invariants

# A run's mass error is round-off of its per-step sums (~1e-16 of what a cell holds, over a few
# hundred steps and a few thousand cells): 1e-12 of the mass leaves room for that and none for
# a scheme that makes mass (PIC made 0.7 % in the closed box below, the divergent remnant
# 1.2e-4 of its material).
MASS_TOL = 1e-12


def disc_in_a_box(method, n=48, gas=True):
    """A heavy disc (on particles unless method is grid) moving through air in a closed box."""
    from mmpc import (Boundaries, Circle, Control, Effects, Everywhere, Grid, IdealGas, Material,
                      Particles, Region, Scene)
    return Scene(grid=Grid(0, 1, 0, 1, n, n),
                 materials=[Material("air", IdealGas(1.4)), Material("disc", IdealGas(1.4))],
                 regions=[Region(Everywhere(), "air", 1.0, 2.5, velocity=(1.0, 0.0)),
                          Region(Circle(0.3, 0.5, 0.1), "disc", 5.0, 0.5, velocity=(1.0, 0.0))],
                 boundaries=Boundaries("wall", "wall", "wall", "wall"),
                 control=Control(t_end=0.3, outputs=1),
                 effects=Effects(gas_dynamics=gas),
                 particles=Particles(method, ("disc",), ppc=4))


@pytest.mark.parametrize("method", ["grid", "mpm", "pic"])
def test_each_materials_mass_in_a_closed_box_with_gas_dynamics(method):
    """The disc runs into the right wall. PIC's air gained 0.72 % and the total energy 0.70 %
    here: its cell update squeezed the air of a crowded cell to 1e-6 of it at 1e5 times its
    density, and a cell whose two faces both drew on it gave more mass than it held, the
    negative remainder then dropped (docs/defects.md)."""
    import mmpc
    r = mmpc.run(disc_in_a_box(method), method=method, on_step=particle_invariants)
    assert booked_mass_error(r.summary) <= MASS_TOL
    s = r.summary
    # the total energy drifts by what the scheme does not conserve (the momentum remap's
    # kinetic-energy return and its floor: -2.3e-6 on this scene for grid and MPM); 1e-4 is that
    # class, the mass PIC used to make brought +7e-3
    assert abs(s["total_energy"] / s["total_energy0"] - 1.0) < 1e-4


@pytest.mark.parametrize("method", ["mpm", "pic"])
def test_each_materials_mass_in_pure_advection(method):
    r = run_case("vortex", method=method, nx=24, ny=24, t_end=0.25,
                 on_step=particle_invariants)
    assert booked_mass_error(r.summary) <= MASS_TOL


@pytest.mark.parametrize("method", ["grid", "mpm", "pic"])
def test_each_materials_mass_in_an_open_box(method):
    """The heavy square carried in through the inflow sides and out of the others: what is there
    plus what left is what was there plus what came in."""
    r = run_case("square", method=method, ratio=1e4, nx=40, ny=40, t_end=3.0)
    assert booked_mass_error(r.summary) <= MASS_TOL


def test_a_remnant_drawn_on_at_both_faces_keeps_its_mass():
    """A cell of "a" holding 1 % of "b", in a flow that leaves it through both faces, with "b" on
    both sides: the concentration method takes "b" first at each face (it is in the acceptor),
    and each face alone may take all of it. Taken twice, the remainder went negative and was
    dropped: 1.2e-4 of "b"'s mass made in 0.02 time units, grid-only. A material's two outflows
    now share what the donor holds (_inline.room_left, cap_to)."""
    import mmpc
    from mmpc import (Boundaries, Control, Effects, Everywhere, Grid, IdealGas, Material, Rect,
                      Region, Scene)

    def u(x, y):
        return 8.0 * (x - 0.5), 0.0 * y
    n, dx = 9, 1.0 / 9
    scene = Scene(grid=Grid(0, 1, 0, 1, n, 2),
                  materials=[Material("a", IdealGas(1.4)), Material("b", IdealGas(1.4))],
                  regions=[Region(Everywhere(), "b", 1.0, 0.0, velocity=u),
                           Region(Rect(4 * dx, 4.99 * dx, 0, 1), "a", 1.0, 0.0, velocity=u)],
                  control=Control(t_end=0.02, outputs=1), effects=Effects(gas_dynamics=False),
                  boundaries=Boundaries("outflow", "outflow", "wall", "wall"))
    r = mmpc.run(scene, on_step=particle_invariants)
    assert booked_mass_error(r.summary) <= MASS_TOL


def test_pic_fills_a_cell_its_particles_leave_with_its_void():
    """Under PIC whole particles leave cells with nothing to fill them (the blast at 40²: the
    hot sphere's particles, few and fast; the 1e4 square did so while its seeding was a
    staircase, and no longer does now that a part-filled cell is seeded with its exact
    boxes). The volume they leave is PIC's void, a material of its own; the fractions sum to
    1 after every step (`check`), and the void holds no mass."""
    seen = []

    def each(h):
        particle_invariants(h)
        seen.append(h.state.vf[h.scene.material_index("pic_void")].max())
    r = run_case("blast", method="pic", nx=40, ny=40, on_step=each)
    names = [m["name"] for m in r.summary["materials"]]
    assert names[-1] == "pic_void" and r.summary["materials"][-1]["mass"] == 0.0
    assert max(seen) > 0.0  # the case does empty cells: the void was needed


def test_check_fails_a_run_that_makes_mass():
    """`--check` holds each material's mass plus what left to its initial mass."""
    from mmpc import cases
    from mmpc.checks import InvariantError, invariants
    from mmpc.solver import Solver
    h = Solver(cases.prepare("sod2", {"nx": 40}).scene)
    h.step(h.choose_dt(0.2))
    invariants(h)
    k, i = h.state.geom.interior
    h.state.rho_m[1, k.start, i.start + 30] *= 1.0 + 1e-8
    with pytest.raises(InvariantError, match="material test: mass"):
        invariants(h)
