"""`--check` (mmpc/checks.py) holds each method to the invariants that method has."""
import pytest

from mmpc.checks import InvariantError


def test_pic_runs_under_check():
    """Classical PIC moves whole particles, so a cell's particles can hold more than the cell
    (V_xi = sum V_p is an MPM identity); the run must still pass `--check`'s other invariants.
    Before the check knew the method, every PIC run failed at step 1 to 3."""
    import mmpc
    r = mmpc.run_case("cross", method="pic", check=True, nx=16, ny=16, t_end=2.0)
    assert r.summary["steps"] > 10


def test_mpm_identity_is_checked():
    """Under MPM the identity is enforced: a particle volume changed by 1e-9 of a cell fails."""
    from mmpc import cases
    from mmpc.checks import particle_invariants
    from mmpc.solver import Solver
    h = Solver(cases.prepare("cross", {"nx": 16, "ny": 16}, "mpm").scene)
    particle_invariants(h)
    h.part.vol[0] *= 1.0 + 1e-9 * h.state.geom.vol.max() / h.part.vol[0]
    with pytest.raises(InvariantError, match="sum of particle volumes"):
        particle_invariants(h)
