"""`mmpc run --explain` lists exactly the stages the steps run and summary.json times, for every
case and method (and the history, band and moving-mesh variants)."""
import pytest

from mmpc import SceneError, cases
from mmpc.driver import Hydro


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
    mod = cases.load_case(name)
    small = {k: 8 for k in ("nx", "ny") if k in mod.PARAMS}
    try:
        case = cases.prepare(name, {**small, **extra}, method, coverage)
    except SceneError:
        pytest.skip("a combination the case refuses (e.g. a moving mesh with inflow)")
    h = Hydro(case.scene)
    for _ in range(3):  # both sweep orders
        h.step(h.choose_dt(case.scene.control.t_end))
    ran = {r["name"] for r in h.timer.report()}
    assert ran == set(Hydro.stage_names(case.scene))
