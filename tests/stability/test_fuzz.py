"""Bad input: fuzzed `--set` values and scenes give a one-line error and status 2 (or run),
never a traceback or a hang."""
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmpc import cli
from mmpc.scene import (Boundary, Control, Grid, IdealGas, Numerics, Particles, SceneError,
                        ThreeTerm)

KEYS = ["nx", "ny", "t_end", "cfl", "ppc", "outputs", "remap_order", "gas_dynamics", "bogus",
        "", "nx ", "NX", "size", "history", "remap", "burn_k", "burn_m", "burn_pref"]
VALUES = st.one_of(
    st.integers(-10**6, 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "", "1e400", "0x10", "1_0", "true", "on", "auto",
                     "-0", "1.5", "abc", "2=3", " 7 ", "false", "peak_pressure",
                     "peak_pressure:max", "origin_x,origin_x", "burn_fraction,peak_density",
                     "peak_pressure:", ","]),
    st.text(max_size=8),
)
TRIED = {"set": 0, "scene": 0}
SEEN = {"set": set(), "scene": set()}  # the outcomes the fuzz reached


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=st.sampled_from(["cross", "sod", "blast", "shell", "nosuch"]),
       sets=st.lists(st.tuples(st.sampled_from(KEYS), VALUES), max_size=3))
def test_set_parser_fuzz(case, sets):
    TRIED["set"] += 1
    argv = ["run", case, "--explain"]
    for k, v in sets:
        argv += ["--set", f"{k}={v}"]
    import io
    import contextlib
    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = cli.main(argv)
        except SystemExit as e:
            code = e.code
    msg = err.getvalue().strip()
    SEEN["set"].add(code)
    assert code in (0, 2), (argv, code, msg)
    if code == 2:
        assert len(msg.splitlines()) == 1 and "Traceback" not in msg, (argv, msg)
    else:
        assert msg == "" and out.getvalue().startswith("# gas dynamics")


NUM = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 10**4),
                st.sampled_from([None, "1", True, [1], 0, -1]))


@settings(max_examples=300, deadline=None)
@given(which=st.sampled_from(["grid", "control", "gas", "three", "boundary", "numerics",
                              "particles"]), a=NUM, b=NUM, c=NUM)
def test_scene_fuzz(which, a, b, c):
    TRIED["scene"] += 1
    make = {
        "grid": lambda: Grid(0.0, a, 0.0, 1.0, b, c),
        "control": lambda: Control(t_end=a, cfl=b, outputs=c),
        "gas": lambda: IdealGas(a),
        "three": lambda: ThreeTerm(a, b, c, 2.0),
        "boundary": lambda: Boundary("inflow", rho=a, e=b, pressure=c),
        "numerics": lambda: Numerics(q_quad=a, q_lin=b, dvol_max=c),
        "particles": lambda: Particles(method="mpm", ppc=a, merge_distance=b, min_volume=c),
    }[which]
    try:
        make()
        SEEN["scene"].add("accepted")
    except SceneError as e:
        SEEN["scene"].add("refused")
        assert "\n" not in str(e)
    except TypeError as e:  # pragma: no cover - a wrong type must be a SceneError
        pytest.fail(f"{which}({a!r}, {b!r}, {c!r}) raised TypeError: {e}")


def test_fuzz_reached_both_outcomes():
    # a fuzz that only ever refused (or only accepted) would not test the other side: the
    # strategies must reach runs that pass and inputs that are refused, for both parsers
    if not (TRIED["set"] and TRIED["scene"]):
        pytest.skip("the fuzz tests did not run in this session")
    print(f"fuzzed inputs: --set {TRIED['set']}, scenes {TRIED['scene']}; outcomes {SEEN}")
    assert SEEN["set"] == {0, 2}
    assert SEEN["scene"] == {"accepted", "refused"}
