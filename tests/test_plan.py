"""`mmpc run --explain` lists exactly the stages the steps run and summary.json times, for every
case and method (and the history, band and moving-mesh variants)."""
import numpy as np
import pytest

import mmpc.state

from mmpc import SceneError, cases
from mmpc.solver import Solver


def _combos():
    out = []
    for name in cases.list_cases():
        sc = cases.prepare(name).scene
        methods = ["grid", "mpm", "pic"] if sc.particles.materials else [None]
        for m in methods:
            out.append((name, m, None, {}))
        if sc.particles.materials:
            out.append((name, "mpm", "band", {"history": "peak_pressure"}))
        out.append((name, None, None, {"remap": "false"}))
    return out


@pytest.mark.parametrize("name,method,coverage,extra", _combos())
def test_explain_lists_the_stages_that_run(name, method, coverage, extra):
    small = {k: 8 for k in ("nx", "ny") if k in cases.prepare(name).params}
    try:
        case = cases.prepare(name, {**small, **extra}, method, coverage)
    except SceneError:
        pytest.skip("a combination the case refuses (e.g. a moving mesh with inflow)")
    h = Solver(case.scene)
    for _ in range(3):  # both sweep orders
        h.step(h.choose_dt(case.scene.control.t_end))
    ran = {r["name"] for r in h.timer.report()}
    assert ran == set(Solver.stage_names(case.scene))


def _small(name, extra=None, method=None, coverage=None):
    small = {k: 12 for k in ("nx", "ny") if k in cases.prepare(name).params}
    return cases.prepare(name, {**small, **(extra or {})}, method, coverage).scene


# the boxes' strain of the step's Lagrangian stage: the move writes it for every particle before
# any read, and a daughter split in the step's second sweep carries a copy of a slot's leftover
# (mmpc/_particles.pyx): not run state, so not compared
STEP_SCRATCH = ("p_sx", "p_sy")


def _final(h):
    return {k: np.array(v) for k, v in h.checkpoint().items() if k not in STEP_SCRATCH}


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k  # bit for bit


def test_a_direct_step_runs_the_dt_stage_first():
    # step(dt) without choose_dt used to take p, q of the previous step (stale): the plan's
    # first stage (EOS, viscosity) now runs first, so the step is the same as after choose_dt
    sc = _small("sod")
    a, b = Solver(sc), Solver(sc)
    for _ in range(4):
        dt = a.choose_dt(sc.control.t_end)
        a.step(dt)
        b.step(dt)
    _same(_final(a), _final(b))


@pytest.mark.parametrize("name,extra,method,coverage", [
    ("shell", {"history": "peak_pressure"}, "mpm", "band"),  # particles, band bits, history
    ("cross", {"history": "origin_x"}, "pic", None),  # no gas dynamics: the frozen p0
    ("sod2", {}, None, None),  # two materials on the grid: the books of the open sides
    ("sod", {"remap": "false"}, None, None),  # the moving mesh
])
def test_a_checkpoint_continues_bit_for_bit_without_seeding(monkeypatch, name, extra, method,
                                                            coverage):
    sc = _small(name, extra, method, coverage)
    full, part = Solver(sc), Solver(sc)
    for _ in range(6):
        full.step(full.choose_dt(sc.control.t_end))
    for _ in range(3):
        part.step(part.choose_dt(sc.control.t_end))
    import mmpc.seeding
    monkeypatch.setattr(mmpc.seeding, "seed", lambda *a, **k: pytest.fail("seeded"))
    monkeypatch.setattr(mmpc.state.State, "paint", lambda *a, **k: pytest.fail("painted"))
    again = Solver.from_checkpoint(sc, part.checkpoint())
    for _ in range(3):
        again.step(again.choose_dt(sc.control.t_end))
    _same(_final(full), _final(again))
    assert int(again.checkpoint()["_schema"]) == mmpc.state.CHECKPOINT_SCHEMA


def test_the_workspace_holds_what_the_plan_needs():
    frozen = Solver(_small("cross", method="grid"))  # pure advection: no gas dynamics
    assert not frozen.gas and not hasattr(frozen.ws, "ux1") and not hasattr(frozen.ws, "mom")
    assert hasattr(frozen.ws, "vfx")
    mesh = Solver(_small("sod", {"remap": "false"}))
    assert not hasattr(mesh.ws, "vfx") and not hasattr(mesh.ws, "dk")
    one = Solver(_small("sod"))
    assert not hasattr(one.ws, "fx") and hasattr(one.ws, "mom")
    assert not hasattr(one.state, "pband") and one.part is None


@pytest.mark.parametrize("bad", [0, -1, 10 ** 6, 1.5, "2"])
def test_threads_is_a_checked_parameter(bad):
    with pytest.raises(SceneError, match="threads"):
        Solver(_small("sod"), threads=bad)
