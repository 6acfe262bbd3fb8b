"""`mmpc run --explain` prints exactly the stages the steps run, in the order they run, and
summary.json times them under the same names, for every case and method (and the history, band
and moving-mesh variants); each stage declares the scratch it uses, and each halo stage
refreshes the fields it names."""
import dataclasses
import time

import numpy as np
import pytest

import mmpc.state

from helpers import explain
from mmpc import SceneError, cases
from mmpc.solver import Solver
from mmpc.stages.workspace import closure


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


# on 8 x 8 cells the blast's hot sphere (r = 0.1) in its 20 x 20 box covers no cell (refused)
TINY = {"blast": {"size": 2.0}}


def _tiny(name, n):
    return {**{k: n for k in ("nx", "ny") if k in cases.prepare(name).params},
            **TINY.get(name, {})}


def _case(name, method, coverage, extra, n=8):
    small = _tiny(name, n)
    try:
        return cases.prepare(name, {**small, **extra}, method, coverage)
    except SceneError:
        pytest.skip("a combination the case refuses (e.g. a moving mesh with inflow)")


def _argv(case, method, coverage, extra, n=8):
    argv = [case]
    for k, v in {**_tiny(case, n), **extra}.items():
        argv += ["--set", f"{k}={v}"]
    if method:
        argv += ["--method", method]
    if coverage:
        argv += ["--particles", coverage]
    return argv


def _wrapped(plan, wrap):
    """The plan with every stage st replaced by wrap(st)."""
    return dataclasses.replace(
        plan, dt=tuple(map(wrap, plan.dt)), lagrange=tuple(map(wrap, plan.lagrange)),
        sweeps={d: tuple(map(wrap, v)) for d, v in plan.sweeps.items()},
        after=tuple(map(wrap, plan.after)))


def _recording(plan, ran):
    """The plan with every stage's body wrapped to append the stage's --explain line to ran."""
    def wrap(st):
        def body(solver, dt, first):
            ran.append(st.explain())
            return st.body(solver, dt, first)
        return dataclasses.replace(st, body=body)
    return _wrapped(plan, wrap)


@pytest.mark.parametrize("name,method,coverage,extra", _combos())
def test_explain_prints_the_stages_that_run_in_their_order(name, method, coverage, extra):
    case = _case(name, method, coverage, extra)
    why, printed = explain(*_argv(name, method, coverage, extra))
    h = Solver(case.scene)
    plan = h.plan
    ran = []
    h.plan = _recording(plan, ran)
    steps = []
    for _ in range(2):  # both sweep orders
        ran.clear()
        h.step(h.choose_dt(case.scene.control.t_end))
        steps.append(list(ran))
    assert steps[0] == printed  # the text a user reads, line by line, in order
    # the odd step runs the y sweep first: the printed x and y blocks swapped
    a = len(plan.dt) + len(plan.lagrange)
    b = a + len(plan.sweeps.get("x", ()))
    c = b + len(plan.sweeps.get("y", ()))
    assert steps[1] == printed[:a] + printed[b:c] + printed[a:b] + printed[c:]
    # summary.json's stages: every printed name once, in the printed order, with its calls
    names = [line.split(":")[0] for line in printed]
    report = h.timer.report()
    assert [r["name"] for r in report] == list(dict.fromkeys(names))
    assert {r["name"]: r["calls"] for r in report} == {n: 2 * names.count(n) for n in names}
    # a name stands for one stage: the same fields wherever it is printed
    assert len(set(printed)) == len(set(names))


class _Only:
    """The workspace as a stage may see it: only the arrays of the groups it declares."""

    def __init__(self, ws, allowed, stage):
        object.__setattr__(self, "_ws", ws)
        object.__setattr__(self, "_allowed", allowed)
        object.__setattr__(self, "_stage", stage)

    def __getattr__(self, name):
        if name not in self._allowed:
            raise AssertionError(f"stage {self._stage} uses ws.{name}, which it does not "
                                 f"declare")
        return getattr(self._ws, name)

    def __setattr__(self, name, value):
        raise AssertionError(f"stage {self._stage} sets ws.{name}")


def _guarded(plan, ws):
    """The plan with every stage's body seeing only the workspace groups it declares."""
    def wrap(st):
        allowed = {a for g in closure(st.needs) for a in ws.groups[g]}

        def body(solver, dt, first):
            solver.ws = _Only(ws, allowed, st.name)
            try:
                return st.body(solver, dt, first)
            finally:
                solver.ws = ws
        return dataclasses.replace(st, body=body)
    return _wrapped(plan, wrap)


@pytest.mark.parametrize("name,method,coverage,extra", _combos())
def test_each_stage_declares_the_scratch_it_uses(name, method, coverage, extra):
    case = _case(name, method, coverage, extra)
    h = Solver(case.scene)
    # the workspace holds exactly the declared groups (and what they are built on)
    assert list(h.ws.groups) == closure(h.plan.needs())
    h.plan = _guarded(h.plan, h.ws)
    ref = Solver(case.scene)
    for _ in range(2):
        dt = h.choose_dt(case.scene.control.t_end)
        h.step(dt)
        ref.step(ref.choose_dt(case.scene.control.t_end))
    assert np.array_equal(h.state.rho, ref.state.rho)  # the guard changes nothing


def _poison_ghosts(h):
    """NaN in every ghost cell of every cell field and every ghost node of every velocity."""
    s, ws = h.state, h.ws
    k0, k1, i0, i1 = h.setup.cells
    inner = np.zeros(s.rho.shape, bool)
    inner[k0:k1, i0:i1] = True
    n0, n1, j0, j1 = h.setup.nodes
    inner_n = np.zeros(s.ux.shape, bool)
    inner_n[n0:n1, j0:j1] = True
    for f in ("rho", "e", "p", "q"):
        getattr(s, f)[~inner] = np.nan
    for f in ("vf", "rho_m", "e_m"):
        getattr(s, f)[:, ~inner] = np.nan
    for f in ("ux", "uy", "ux1", "uy1"):
        if hasattr(s if f in ("ux", "uy") else ws, f):
            getattr(s if f in ("ux", "uy") else ws, f)[~inner_n] = np.nan
    return ~inner, ~inner_n


@pytest.mark.parametrize("name,method,extra", [
    ("blast", "mpm", {}),  # gas dynamics, two materials on particles, axis / outflow sides
    ("cross", "grid", {"gas_dynamics": "on"}),  # inflow sides
    ("deform", "mpm", {}),  # a time-dependent frozen velocity
    ("vortex", "grid", {}),  # the compression of a frozen field
])
def test_a_halo_stage_refreshes_the_fields_it_names_and_no_other(name, method, extra):
    case = _case(name, method, None, extra, n=10)
    h = Solver(case.scene)
    h.step(h.choose_dt(case.scene.control.t_end))
    halos = {st.name: st for st in h.plan.stages() if st.fields}
    assert halos
    for st in halos.values():
        cells, nodes = _poison_ghosts(h)
        st.body(h, 0.0, True)
        arrays = {f: getattr(h.state, f) for f in ("rho", "e", "p", "q", "vf", "rho_m", "e_m",
                                                   "ux", "uy")}
        arrays.update({f: getattr(h.ws, f) for f in ("ux1", "uy1") if hasattr(h.ws, f)})
        for f, a in arrays.items():
            ghosts = a[..., nodes] if f.startswith("u") else a[..., cells]
            if f in st.fields:
                assert np.isfinite(ghosts).all(), (st.name, f)
            else:
                assert np.isnan(ghosts).all(), (st.name, f)


def test_the_stage_times_are_exclusive_and_add_up_to_the_step():
    # each stage is timed on its own (a halo refresh is a stage, not time inside another), so
    # the stage times add up to the time of the steps, less the loop over the plan (~1 us a
    # stage: 0.3 % of this step; the halos are 5 % of it, so counting them twice would show)
    sc = cases.prepare("shell", {"nx": 120, "ny": 120}, "grid").scene
    h = Solver(sc)
    h.step(h.choose_dt(sc.control.t_end))
    h.timer.reset()
    t0 = time.perf_counter()
    for _ in range(10):
        h.step(h.choose_dt(sc.control.t_end))
    wall = time.perf_counter() - t0
    staged = sum(h.timer.seconds.values())
    assert abs(staged - wall) <= 0.02 * wall, (staged, wall)


def _small(name, extra=None, method=None, coverage=None):
    return _case(name, method, coverage, extra or {}, n=12).scene


def _final(h):
    return {k: np.array(v) for k, v in h.checkpoint().items()}


def test_the_checkpoint_holds_no_step_scratch():
    """The boxes' strain of a step's Lagrangian stage (mmpc/particles.py SCRATCH) is made by
    the move before any read: not run state, so not in a checkpoint (a restart is bit for bit
    without it: tests/test_hostile.py, tests/test_api.py)."""
    from mmpc.particles import FIELDS, SCRATCH
    h = Solver(_small("cross", method="mpm"))
    h.step(h.choose_dt(1.0))
    keys = h.checkpoint().keys()
    assert not any(f"p_{name}" in keys for name in SCRATCH)
    assert all(f"p_{name}" in keys for name in FIELDS)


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
    assert hasattr(frozen.ws, "vfx") and "material_sweep" in frozen.ws.groups
    mesh = Solver(_small("sod", {"remap": "false"}))
    assert not hasattr(mesh.ws, "vfx") and not hasattr(mesh.ws, "dk") and not mesh.ws.groups
    one = Solver(_small("sod"))
    assert not hasattr(one.ws, "fx") and hasattr(one.ws, "mom")
    assert not hasattr(one.state, "pband") and one.part is None


def test_a_stage_renamed_allocates_the_same():
    # the workspace reads the stages' declarations, not their names
    sc = _small("shell", method="mpm")
    h = Solver(sc)
    renamed = dataclasses.replace(h.plan, lagrange=tuple(
        dataclasses.replace(st, name=st.name + "_renamed") for st in h.plan.lagrange))
    from mmpc.stages.workspace import Workspace
    ws = Workspace(sc, h.setup, h.state.rho.shape, renamed.needs(), 1)
    assert ws.groups == h.ws.groups


@pytest.mark.parametrize("bad", [0, -1, 10 ** 6, 1.5, "2"])
def test_threads_is_a_checked_parameter(bad):
    with pytest.raises(SceneError, match="threads"):
        Solver(_small("sod"), threads=bad)
