"""`--check` (mmpc/checks.py) holds each method to the invariants that method has."""
import numpy as np
import pytest

from mmpc.checks import PARTICLE_VOL_TOL, InvariantError


def _identity_error(h):
    """The largest |sum V_p - V_xi| over the cells of the particle materials, per cell volume."""
    s, P, g = h.state, h.part, h.state.geom
    n, worst = P.n, 0.0
    for m in h.pmats:
        sel = P.mat[:n] == m
        V = np.zeros(s.rho.shape)
        np.add.at(V, (P.pk[:n][sel], P.pi[:n][sel]), P.vol[:n][sel])
        I = g.interior
        worst = max(worst, float((np.abs(V - s.vf[m] * g.vol)[I] / g.vol[I]).max()))
    return worst


def test_pic_runs_under_check(monkeypatch):
    """Classical PIC moves whole particles, so a cell's particles can hold more than the cell
    (V_xi = sum V_p is an MPM identity); the run must still pass `--check`'s other invariants.
    Before the check knew the method, every PIC run failed at step 1 to 3."""
    import mmpc
    import mmpc.checks
    seen = []
    check = mmpc.checks.particle_invariants

    def counted(h):  # the check `check=True` runs, counted, and what PIC does to the identity
        seen.append(_identity_error(h))
        check(h)
    monkeypatch.setattr(mmpc.checks, "particle_invariants", counted)
    r = mmpc.run_case("cross", method="pic", check=True, nx=16, ny=16, t_end=2.0)
    assert len(seen) == r.summary["steps"] > 10  # the check ran after every step
    # and PIC broke the MPM identity, which the check let pass: the run tested the exemption
    assert max(seen) > 1e3 * PARTICLE_VOL_TOL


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
