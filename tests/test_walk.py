"""The sweeps walk their lines in memory order (the y sweep's transposed arrays are contiguous
across lines, so there faces and cells go line-interleaved), cut into blocks of lines run on
threads, and the particles a sweep makes are put back in line-by-line order with line-by-line
ids. The result must not depend on the walk or the threads: here every grid array a sweep takes
is handed over in the other memory order (same values), which makes the x sweep walk
interleaved and the y sweep line by line, or the run takes 1 or 3 threads, and the runs must
agree bit for bit."""
import numpy as np
import pytest

from helpers import run_case
from mmpc import _multi, _particles, _psweep, _remap


def other_order(a):
    """a's values with its last two axes in the other memory order (a view with a's shape): an
    array contiguous along its last axis becomes contiguous along the one before, and back."""
    if a.strides[-1] <= a.strides[-2]:
        return np.ascontiguousarray(a.swapaxes(-1, -2)).swapaxes(-1, -2)
    return np.ascontiguousarray(a)


def ran(call):
    """call, counting its calls in call.calls: a test that patches a kernel checks that the
    stages called the patch (a stage holding the kernel by its own name would not)."""
    def counted(*args):
        counted.calls += 1
        return call(*args)
    counted.calls = 0
    return counted


def flipped_sweep(kernel):
    """particle_sweep with every array of its SweepGrid (all typed strided) of two or more axes
    in the other memory order; the results go back into the caller's arrays."""
    @ran
    def call(grid, *args):
        given = grid.arrays
        new = {k: other_order(a) if a.ndim >= 2 else a for k, a in given.items()}
        out = kernel(_particles.SweepGrid(grid.axis, grid.radial, grid.ng, **new), *args)
        for k, a in given.items():
            if new[k] is not a:
                a[...] = new[k]
        return out
    return call


def flipped_mm(kernel):
    """advect_mm with every array of its Materials and SweepFaces and its cell volumes in the
    other memory order (its SweepWork is its own, C-contiguous); the results go back into the
    caller's arrays."""
    @ran
    def call(first, order, mats, vol, faces, work, r0, r1):
        m = {k: other_order(a) for k, a in mats.arrays.items()}
        f = {k: other_order(a) for k, a in faces.arrays.items()}
        out = kernel(first, order, _multi.Materials(**m), other_order(vol),
                     _multi.SweepFaces(**f), work, r0, r1)
        for given, new in ((mats.arrays, m), (faces.arrays, f)):
            for k, a in given.items():
                a[...] = new[k]
        return out
    return call


def final(res):
    s = res.state
    arrays = [s.rho, s.e, s.vf, s.rho_m, s.e_m, s.ux, s.uy]
    P = res.solver.part
    if P is not None:
        arrays += [P.x[:P.n], P.y[:P.n], P.wx[:P.n], P.wy[:P.n], P.vol[:P.n], P.rho[:P.n],
                   P.e[:P.n], P.pid[:P.n], P.lin[:P.n]]
    return arrays


# advect_mm's Materials, SweepFaces and cell volumes and particle_sweep's grid-side arrays are
# all typed strided (their C-contiguous work is their own: SweepWork, ParticleWork).


@pytest.mark.parametrize("method", ["grid", "mpm", "pic"])
def test_the_walk_does_not_change_the_result(monkeypatch, method):
    ref = final(run_case("cross", method=method, nx=40, ny=40, t_end=2.0))
    sweep, mm = flipped_sweep(_psweep.particle_sweep), flipped_mm(_multi.advect_mm)
    monkeypatch.setattr(_psweep, "particle_sweep", sweep)
    monkeypatch.setattr(_multi, "advect_mm", mm)
    res = run_case("cross", method=method, nx=40, ny=40, t_end=2.0)
    got = final(res)
    # every sweep went through the patch: two a step
    patched = mm if method == "grid" else sweep
    assert patched.calls == 2 * res.summary["steps"] > 0
    assert len(ref) == len(got)
    for a, b in zip(ref, got):
        assert a.shape == b.shape
        assert np.array_equal(a, b)  # bit for bit: same arithmetic in the same order


def blast_hot_on_particles(**params):
    """The blast in r-z with gas dynamics and a history variable, particles in the hot gas
    only: the expanding ambient gas (donors drained through both faces) on the grid sweep."""
    import dataclasses
    from helpers import prepare
    case = prepare("blast", "mpm", None, **params)
    parts = dataclasses.replace(case.scene.particles, materials=("hot",))
    return dataclasses.replace(case, scene=dataclasses.replace(case.scene, particles=parts))


@pytest.mark.parametrize("name, params, threads", [
    # the cross: pure advection, edges inside cells, new particles (ppc 4, cfl 0.25); PPM
    # (order 2 for the grid materials); the band (grid-form cross outside it)
    ("cross", dict(nx=50, ny=50, t_end=2.0, ppc=4, cfl=0.25), "1"),
    ("cross", dict(nx=50, ny=50, t_end=2.0, remap_order=3), "1"),
    ("cross", dict(nx=50, ny=50, t_end=2.0, coverage="band"), "3"),
    ("blast", dict(nx=40, ny=40, t_end=10.0, history="peak_pressure"), "3"),
])
def test_lines_without_particle_material_go_by_the_grid_sweep_bit_for_bit(monkeypatch, name,
                                                                            params, threads):
    """A line of the particle sweep with no particle and no particle material in grid form
    goes by the grid sweep (_psweep.grid_lines, _multi._mm_lines): the same fluxes and cells
    as the particle sweep's own faces and cells make there, so the run is the same bit for bit
    (docs/decisions.md, "Lines without particle material go by the grid sweep"): fields,
    particles, their history and its grid copy, and the books (what left through the open
    sides: the particles' face fluxes)."""
    from helpers import _run
    monkeypatch.setenv("MMPC_THREADS", threads)  # 3: blocks of lines on threads
    params = dict(params)
    coverage = params.pop("coverage", None)

    def go():
        if name == "blast":
            return _run(blast_hot_on_particles(**params), on_step=count)
        return run_case(name, method="mpm", coverage=coverage, on_step=count, **params)
    lines = []
    count = lambda h: lines.append(int(np.asarray(h.ws.pwork.glines).sum()))
    on = go()
    old = _psweep.grid_lines_on(False)
    try:
        off = go()
    finally:
        _psweep.grid_lines_on(old)
    # most lines hold no particle material (else this run would show nothing); none without
    assert min(lines[:len(lines) // 2]) > 0.5 * params["nx"] and max(lines[len(lines) // 2:]) == 0
    P, Q = on.solver.part, off.solver.part
    for a, b in zip(final(on) + [P.h[:, :P.n], P.hg], final(off) + [Q.h[:, :Q.n], Q.hg]):
        assert a.shape == b.shape
        assert np.array_equal(a, b)  # bit for bit: the same arithmetic in the same order
    for k in ("mass_out", "ie_out", "mass_out_m"):
        assert np.array_equal(getattr(on.state.books, k), getattr(off.state.books, k)), k
    assert on.state.books.ke_floor_added == off.state.books.ke_floor_added


def flipped_remap(kernel):
    """A single-material remap kernel with every array of two axes, the Direction's cell volumes
    too, in the other memory order (the x sweep then walks across its lines, the y sweep line by
    line); results back into the caller's arrays."""
    @ran
    def call(*args):
        new = list(args)
        for i, a in enumerate(args):
            if isinstance(a, np.ndarray) and a.ndim == 2:
                new[i] = other_order(a)
            elif isinstance(a, _remap.Direction):
                new[i] = _remap.Direction(other_order(a.vol), a.width, (a.c0, a.c1),
                                          (a.n0, a.n1, a.j0, a.j1))
        out = kernel(*new)
        for i, a in enumerate(args):
            if new[i] is not a and isinstance(a, np.ndarray):
                a[...] = new[i]
        return out
    return call


@pytest.mark.parametrize("order", [2, 3])
def test_the_single_material_walk_does_not_change_the_result(monkeypatch, order):
    # one material, r-z, not square: both sweeps, and lines of different lengths in x and y
    params = dict(method="grid", materials=1, nx=30, ny=26, t_end=20.0, remap_order=order)
    ref = run_case("blast", **params)
    assert "advect_cells_x" in ref.solver.plan.names()
    cells, mom = flipped_remap(_remap.advect_cells), flipped_remap(_remap.advect_mom)
    monkeypatch.setattr(_remap, "advect_cells", cells)
    monkeypatch.setattr(_remap, "advect_mom", mom)
    got = run_case("blast", **params)
    assert cells.calls == mom.calls == 2 * got.summary["steps"] > 0  # the patches ran
    for a, b in zip(final(ref), final(got)):
        assert np.array_equal(a, b)  # bit for bit: same arithmetic in the same order


@pytest.mark.parametrize("name, method, params", [
    ("cross", "mpm", {}),
    ("blast", "mpm", {"nx": 40, "ny": 40, "t_end": 20.0, "history": "peak_pressure,origin_x"}),
    ("shell", "mpm", {"nx": 44, "ny": 44, "t_end": 0.2}),
    ("cross", "grid", {}),
    # one material: the Lagrangian kernels, the cell and momentum sweeps, the energy return
    ("noh", "grid", {"geometry": "cylindrical", "nx": 40, "ny": 40, "t_end": 0.3}),
    ("blast", "grid", {"materials": 1, "nx": 44, "ny": 40, "t_end": 20.0, "remap_order": 3}),
])
def test_the_threads_do_not_change_the_result(monkeypatch, name, method, params):
    runs = []
    for nt in ("1", "3"):  # 3 blocks on this 2-core machine: uneven cuts, more than cores
        monkeypatch.setenv("MMPC_THREADS", nt)
        res = run_case(name, method=method, **params)
        assert res.summary["threads"] == int(nt)
        runs.append(final(res) + ([res.solver.part.h[:, :res.solver.part.n]]
                                  if res.solver.part is not None else []))
    for a, b in zip(*runs):
        assert a.shape == b.shape
        assert np.array_equal(a, b)


def test_the_time_step_limit_is_the_first_of_equal_limits_at_any_thread_count():
    # a uniform state at rest but for one row: every cell of the other rows gives the same
    # Courant limit, so the limiting cell is a tie broken by the scan order; the blocks of rows
    # must keep it (the first cell of the scan), not the first cell of the last block
    from mmpc import _lagrange
    n, G = 48, 2
    shape = (n + 2 * G, n + 2 * G)
    rho, e = np.ones(shape), np.full(shape, 2.5)
    p, cs, q = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    ux, uy = np.zeros((shape[0] + 1, shape[1] + 1)), np.zeros((shape[0] + 1, shape[1] + 1))
    e[G + 30, :] = 0.5  # a colder row: a larger limit there, the tie elsewhere
    h = np.ones(shape[1])
    axes = _lagrange.GridAxes(h, h, h, np.ones(shape[0] + 1))
    prm = dict(q_quad=2.0, q_lin=0.1, cfl=0.5, dvol_max=0.1, viscosity=True)
    eos = np.array([1.4, 0.0, 0.0, 0.0])
    got = {t: _lagrange.eos_visc_dt(rho, e, p, cs, q, ux, uy, axes, eos, prm, G, G + n, G,
                                    G + n, True, t) for t in (1, 2, 3, 5)}
    assert got[1][2:] == (G, G)  # the scan's first cell
    assert all(g == got[1] for g in got.values())
