"""The session's run cache (tests/helpers.py): one run per case and parameters, whoever asks,
the same numbers as an unchecked run, and read-only."""
import numpy as np
import pytest

from helpers import RUN_COUNT, run_case, run_key, shared_run


def test_defaults_and_the_cases_own_method_are_one_key():
    from mmpc.cases import prepare
    slab = prepare("slab")
    nx = slab.params["nx"]
    assert run_key("slab", ppc=1) == run_key("slab", method=slab.method, ppc=1, nx=nx)
    assert run_key("slab", ppc=1) == run_key("slab", ppc="1")  # parsed as the CLI would
    assert run_key("sod", nx=100) == run_key("sod", nx=100, remap_order=2, direction="x")
    assert run_key("sod", nx=100) != run_key("sod", nx=100, remap_order=1)
    assert run_key("cross") != run_key("cross", method="grid")
    assert run_key("cross", method="mpm") != run_key("cross", method="mpm", coverage="band")


def test_a_shared_run_runs_once_is_read_only_and_equals_an_unchecked_run():
    a = shared_run("slab", method="mpm", ppc=1)
    b = shared_run("slab", ppc=1)
    assert a is b and RUN_COUNT[run_key("slab", ppc=1)] == 1
    with pytest.raises(ValueError, match="read-only"):
        a.state.rho[...] = 0.0
    # the per-step check only reads the state: bit for bit the run without it
    c = run_case("slab", method="mpm", ppc=1)
    for k in ("rho", "e", "vf", "rho_m", "e_m", "ux", "uy"):
        assert np.array_equal(getattr(a.state, k), getattr(c.state, k)), k
    P, Q = a.solver.part, c.solver.part
    assert P.n == Q.n and np.array_equal(P.vol[:P.n], Q.vol[:Q.n])
    assert a.summary["errors"] == c.summary["errors"]


def test_a_stronger_check_runs_again_and_then_serves_every_ask():
    key = run_key("slab", ppc=2)
    a = shared_run("slab", ppc=2)
    n = RUN_COUNT[key]
    b = shared_run("slab", ppc=2, check="particles")  # V_xi = sum V_p after every step
    assert RUN_COUNT[key] == n + 1 and b is not a
    assert shared_run("slab", ppc=2) is b and RUN_COUNT[key] == n + 1
    assert np.array_equal(a.state.vf, b.state.vf)
