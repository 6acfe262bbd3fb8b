"""The sweeps walk their lines in memory order (the y sweep's transposed arrays are contiguous
across lines, so there faces and cells go line-interleaved), cut into blocks of lines run on
threads, and the particles a sweep makes are put back in line-by-line order with line-by-line
ids. The result must not depend on the walk or the threads: here every grid array a sweep takes
is handed over in the other memory order (same values), which makes the x sweep walk
interleaved and the y sweep line by line, or the run takes 1 or 3 threads, and the runs must
agree bit for bit."""
import numpy as np
import pytest

from conftest import run_case
from mmpc import _multi, _particles

def other_order(a):
    """a's values in memory with its last two axes swapped (a view with a's shape)."""
    return np.ascontiguousarray(a.swapaxes(-1, -2)).swapaxes(-1, -2)


def flipped(kernel, keep_positions):
    def call(*args):
        new = list(args)
        for i, a in enumerate(args):
            if isinstance(a, np.ndarray) and a.ndim >= 2 and i not in keep_positions:
                new[i] = other_order(a)
        out = kernel(*new)
        for i, a in enumerate(args):
            if new[i] is not a:
                a[...] = new[i]  # results back into the caller's arrays
        return out
    return call


def final(res):
    s = res.state
    arrays = [s.rho, s.e, s.vf, s.rho_m, s.e_m, s.ux, s.uy]
    P = res.hydro.part
    if P is not None:
        arrays += [P.x[:P.n], P.y[:P.n], P.wx[:P.n], P.wy[:P.n], P.vol[:P.n], P.rho[:P.n],
                   P.e[:P.n], P.pid[:P.n], P.lin[:P.n]]
    return arrays


# positions of the arguments typed C-contiguous (::1) in their last axis, which keep their
# order (particle_sweep: the per-thread work avail, cls, onp, pmf, and ph, prev; advect_mm:
# avail, cls, prev; see mmpc/_particles.pyx, mmpc/_multi.pyx). A wrong position shows as the
# kernel refusing a non-contiguous array, not as a pass.
PARTICLE_KEEP = {40, 41, 42, 46, 49, 55}
MULTI_KEEP = {15, 16, 19}


@pytest.mark.parametrize("method", ["grid", "mpm", "pic"])
def test_the_walk_does_not_change_the_result(monkeypatch, method):
    ref = final(run_case("cross", method=method, nx=40, ny=40, t_end=2.0))
    monkeypatch.setattr(_particles, "particle_sweep",
                        flipped(_particles.particle_sweep, PARTICLE_KEEP))
    monkeypatch.setattr(_multi, "advect_mm", flipped(_multi.advect_mm, MULTI_KEEP))
    got = final(run_case("cross", method=method, nx=40, ny=40, t_end=2.0))
    for a, b in zip(ref, got):
        assert a.shape == b.shape
        assert np.array_equal(a, b)  # bit for bit: same arithmetic in the same order


@pytest.mark.parametrize("name, method, params", [
    ("cross", "mpm", {}),
    ("blast", "mpm", {"nx": 40, "ny": 40, "t_end": 20.0, "history": "peak_pressure,origin_x"}),
    ("shell", "mpm", {"nx": 44, "ny": 44, "t_end": 0.2}),
    ("cross", "grid", {}),
])
def test_the_threads_do_not_change_the_result(monkeypatch, name, method, params):
    runs = []
    for nt in ("1", "3"):  # 3 blocks on this 2-core machine: uneven cuts, more than cores
        monkeypatch.setenv("MMPC_THREADS", nt)
        res = run_case(name, method=method, **params)
        assert res.summary["threads"] == int(nt)
        runs.append(final(res) + ([res.hydro.part.h[:, :res.hydro.part.n]]
                                  if res.hydro.part is not None else []))
    for a, b in zip(*runs):
        assert a.shape == b.shape
        assert np.array_equal(a, b)
