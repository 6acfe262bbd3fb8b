"""Scene validation and initial painting."""
import numpy as np
import pytest

import mmpc
from mmpc import (Boundaries, Boundary, Circle, Control, Everywhere, Grid, IdealGas, Material,
                  Rect, Region, Scene, SceneError, ThreeTerm)
from mmpc.state import State


def base(**kw):
    args = dict(grid=Grid(0, 1, 0, 1, 10, 10), materials=[Material("gas", IdealGas(1.4))],
                regions=[Region(Everywhere(), "gas", 1.0, 1.0)], control=Control(t_end=1.0))
    args.update(kw)
    return Scene(**args)


@pytest.mark.parametrize("make,field", [
    (lambda: Region(Everywhere(), "gas", -1.0), "rho"),
    (lambda: IdealGas(1.0), "gamma"),
    (lambda: IdealGas(0.5), "gamma"),
    (lambda: ThreeTerm(10, 4, 5, 1.0), "gamma"),
    (lambda: Boundary("periodicish"), "boundary kind"),
    (lambda: Grid(0, 1, 0, 1, 0, 10), "nx"),
    (lambda: Grid(0, 1, 0, 1, 10, -1), "ny"),
    (lambda: Grid(1, 0, 0, 1, 10, 10), "x1"),
    (lambda: Grid(0, 1, -1, 1, 10, 10, "axisymmetric"), "y0"),
    (lambda: Grid(0, 1, 0, 1, 10, 10, "spherical"), "geometry"),
    (lambda: Control(t_end=1.0, cfl=0.0), "cfl"),
    (lambda: Control(t_end=1.0, cfl=1.01), "cfl"),
    (lambda: Control(t_end=float("nan")), "t_end"),
    (lambda: base(regions=[Region(Everywhere(), "steel", 1.0)]), "material"),
    (lambda: base(boundaries=Boundaries(bottom="axis")), "axis"),
    (lambda: base(grid=Grid(0, 1, 0, 1, 4, 4, "axisymmetric"),
                  boundaries=Boundaries(bottom="outflow")), "axis"),
])
def test_bad_scenes_raise_one_line(make, field):
    with pytest.raises(SceneError) as e:
        make()
    msg = str(e.value)
    assert "\n" not in msg and field in msg


def test_cfl_one_is_allowed():
    assert Control(t_end=1.0, cfl=1.0).cfl == 1.0


def test_scene_is_frozen():
    s = base()
    with pytest.raises(Exception):
        s.grid = None


def test_rectangle_fractions_are_exact_in_rz():
    # a rectangle cutting cells: in r-z the covered volume weights radius (V = int y dA)
    sc = base(grid=Grid(0, 1, 0, 1, 4, 4, "axisymmetric"), boundaries=Boundaries(bottom="axis"),
              regions=[Region(Everywhere(), "gas", 1.0), Region(Rect(0, 0.6, 0, 0.6), "gas", 3.0)])
    s = State(sc)
    mass = s.mass()
    exact = 1.0 * 0.5 + 2.0 * (0.6 * 0.6 ** 2 / 2)  # per radian: int_0^1 y dy = 1/2, times x
    assert mass == pytest.approx(exact, rel=1e-14)


def test_circle_fraction_subsampled_converges():
    # quarter disc r < 0.5 in a unit square, planar: area pi / 16; sub-sampling error O(h/s)
    for sub, tol in ((4, 2e-3), (16, 3e-4)):
        sc = base(regions=[Region(Everywhere(), "gas", 1.0), Region(Circle(0, 0, 0.5), "gas", 2.0)],
                  numerics=mmpc.Numerics(subsample=sub))
        s = State(sc)
        assert s.mass() - 1.0 == pytest.approx(np.pi / 16, abs=tol)


def test_region_velocity_callable_reaches_nodes():
    sc = base(regions=[Region(Everywhere(), "gas", 1.0, velocity=lambda x, y: (x, -y))])
    s = State(sc)
    g = s.geom
    X, Y = np.meshgrid(g.xn, g.yn)
    assert np.array_equal(s.ux, X) and np.array_equal(s.uy, -Y)


@pytest.mark.parametrize("timed", [False, True])
def test_a_velocity_function_is_evaluated_once_for_the_start(timed):
    # the check before painting and the painting share the nodes' values at t = 0 (a function
    # costs a pass over the nodes: Noh's radial one was a fifth of the painting at 960^2); a
    # time-dependent one is tried at VELOCITY_TIMES times, t = 0 among them, and no more.
    # Under a smaller region the later region's velocity still wins where it lies
    from mmpc.state import VELOCITY_TIMES
    calls = []

    def swirl(x, y, t=None):
        calls.append(t)
        return y, -x

    f = (lambda x, y, t: swirl(x, y, t)) if timed else (lambda x, y: swirl(x, y))
    sc = base(regions=[Region(Everywhere(), "gas", 1.0, velocity=f),
                       Region(Rect(0.0, 0.5, 0.0, 1.0), "gas", 1.0, velocity=(2.0, 3.0))])
    s = State(sc)
    assert len(calls) == (VELOCITY_TIMES if timed else 1)
    X, Y = np.meshgrid(s.geom.xn, s.geom.yn)
    inner = (X > 0.0) & (X < 1.0) & (Y > 0.0) & (Y < 1.0)  # (the walls' nodes are theirs)
    left, right = inner & (X <= 0.5), inner & (X > 0.5)
    assert np.array_equal(s.ux[right], Y[right]) and np.array_equal(s.uy[right], -X[right])
    assert np.all(s.ux[left] == 2.0) and np.all(s.uy[left] == 3.0)


def test_the_scene_layer_imports_no_compiled_module():
    # a user builds a scene (history variables and all) without loading a kernel: mmpc.scene's
    # import graph is pure Python (history.py once loaded _plagrange for its codes)
    import os
    import subprocess
    import sys
    from helpers import ROOT
    code = """if True:
        import importlib.machinery, sys
        ext = tuple(importlib.machinery.EXTENSION_SUFFIXES)
        def compiled():
            return sorted(m for m, mod in list(sys.modules.items()) if m.startswith("mmpc")
                          and str(getattr(mod, "__file__", "")).endswith(ext))
        import mmpc.scene
        print(mmpc.scene.__file__)
        from mmpc import Particles, Scene  # noqa: F401
        Particles("mpm", ("a",), history=("peak_pressure:max", "burn_fraction"))
        print(compiled())
        import mmpc.solver  # the kernels: seen as compiled modules
        print(len(compiled()) > 0)
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # this checkout's mmpc
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    where, loaded, kernels = r.stdout.split("\n")[:3]
    assert where == str(ROOT / "mmpc" / "scene.py")
    assert (loaded, kernels) == ("[]", "True"), r.stdout


def test_a_run_loads_scipy_and_pyvista_only_where_it_uses_them(tmp_path):
    # a whole CLI run of Noh (files written) needs neither: scipy (1 s of the start-up on this
    # machine) is the exact Riemann and Sedov solutions' alone, pyvista the rendering's
    import os
    import subprocess
    import sys
    from helpers import ROOT
    code = f"""if True:
        import sys
        from mmpc.cli import main
        code = main(["run", "noh", "--set", "nx=20", "--out", {str(tmp_path / "noh")!r}])
        print(code, sorted({{m.split(".")[0] for m in sys.modules}} & {{"scipy", "pyvista"}}))
        from mmpc.exact import riemann
        riemann(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4, 1.4)  # the solution that does use scipy
        print("scipy" in sys.modules)
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[-3:-1] == ["0 []", "True"], r.stdout


def test_the_cases_use_only_the_public_modules():
    # a case script is what a user copies: it builds its scene from mmpc, its parameters from
    # mmpc.params and its exact answers from mmpc.analysis and mmpc.exact, never from the
    # modules the solver is made of (mmpc.state.G, cell_fractions, State did)
    import ast
    from mmpc.cases import CASES_DIR
    public = {"mmpc", "mmpc.params", "mmpc.analysis", "mmpc.exact"}
    for path in sorted(CASES_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0
                     else [])
            for name in names:
                if name.split(".")[0] == "mmpc":
                    assert name in public, f"{path.name} imports {name}"


@pytest.mark.parametrize("geometry", ["planar", "axisymmetric"])
@pytest.mark.parametrize("n", [23, 64])
def test_whole_cells_are_painted_as_their_samples_would_be(geometry, n):
    # cell_fractions leaves unsampled the cells a circle, an annulus or a half-plane holds or
    # misses whole: it must give, bit for bit, what sampling every cell gives (a cut cell taken
    # for whole would be off by its cut fraction, up to 1)
    from mmpc import Annulus, HalfPlane
    from mmpc.geometry import G, Geometry
    from mmpc.paint import _sampled, cell_fractions
    g = Geometry(Grid(0.0, 1.0, 0.0, 1.0, n, n, geometry))
    xl, xr = g.xn[G:G + n], g.xn[G + 1:G + n + 1]
    yb, yt = g.yn[G:G + n], g.yn[G + 1:G + n + 1]
    shapes = [Circle(0.5, 0.45, 0.3), Circle(0.0, 0.0, 0.61), Annulus(0.5, 0.0, 0.2, 0.37),
              Annulus(0.31, 0.52, 0.0, 0.25), HalfPlane(1.0, 2.0, 1.1), HalfPlane(-1.0, 0.0, -0.507)]
    for shape in shapes:
        every = _sampled(shape, g.planar, 4, xl[None, :], xr[None, :], yb[:, None], yt[:, None])
        got = cell_fractions(shape, g, 4)
        assert np.array_equal(got, every), shape
        assert 0 < np.count_nonzero((got > 0) & (got < 1)) < n * n / 2  # cut cells were sampled
