"""Helpers the test modules share (no test module imports another): running a case, a
session-wide cache of runs, the CLI in-process, mass bookkeeping, the hand-made particle
line and the one-cell merge of tests/test_particles.py and tests/test_reference.py."""
import contextlib
import io
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def run_case(name, out=None, on_step=None, method=None, coverage=None, **params):
    """Run a case from cases/ with overrides; return the Result (errors in .summary)."""
    return _run(prepare(name, method, coverage, **params), out, on_step)


def prepare(name, method=None, coverage=None, **params):
    """The case with its parameters resolved and its scene built (mmpc.cases.prepare)."""
    from mmpc import cases
    return cases.prepare(name, params, method, coverage)


def _run(case, out=None, on_step=None):
    from mmpc import run
    return run(case.scene, out, method=case.method, analyse=case.analyse(), case=case.name,
               on_step=on_step, monitor=case.monitor(), script=case.path)


# ---- the session's run cache -------------------------------------------------------------

_RUNS = {}
RUN_COUNT = {}  # key -> how many times the cache ran it (tests/test_helpers.py reads it)


def _key(case):
    part = case.scene.particles
    return (case.name, tuple(sorted(case.params.items())),
            part.method if part.materials else None, part.coverage if part.materials else None)


def run_key(name, method=None, coverage=None, **params):
    """What decides a run: the case, its parameters after defaults and parsing (so nx=100 and
    nx=100, remap_order=2 at the default order are one run), the particle method and coverage
    of the scene they build (so method=None and the case's own method are one run)."""
    return _key(prepare(name, method, coverage, **params))


def _freeze(res):
    """A shared run is read by many tests: its arrays are made read-only, so a test that
    writes into one fails at once instead of changing what the next test reads."""
    holders = [res.state]
    if res.solver.part is not None:
        holders.append(res.solver.part)
    if res.solver.moving_mesh is not None:
        holders.append(res.solver.moving_mesh)
    for h in holders:
        for v in vars(h).values():
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
    return res


def shared_run(name, method=None, coverage=None, check="fields", **params):
    """The run of a case once per session, whichever module asks first; later asks with the
    same case, parameters, method and coverage get the same Result (read-only).

    Every shared run is checked after every step. check="fields": mmpc.checks.invariants
    (finite fields, non-negative densities, volume fractions in [0, 1] summing to 1; ~7 % of
    a particle run). check="particles": under MPM mmpc.checks.particle_invariants as well
    (V_xi = sum V_p, positive volumes, the cap, the band; ~30 % of a particle run, so only
    where a test asks; classical PIC keeps none of those by design: its particles jump whole).
    A check only reads the state, so it does not change the run: a test that asked for a
    weaker check (or none) gets the same numbers, checked as well; one that asks for a
    stronger check than the cached run had gets the run again, with it."""
    from mmpc.checks import invariants, particle_invariants
    case = prepare(name, method, coverage, **params)
    key = _key(case)
    level = CHECKS.index(check)
    if key not in _RUNS or _RUNS[key][0] < level:
        hook = particle_invariants if check == "particles" and key[2] == "mpm" else invariants
        res = _freeze(_run(case, on_step=hook))
        _RUNS[key] = (level, res)
        RUN_COUNT[key] = RUN_COUNT.get(key, 0) + 1
    return _RUNS[key][1]


CHECKS = ("fields", "particles")  # in order of strength


# ---- the CLI in the test's own process ---------------------------------------------------

def cli(*argv):
    """`mmpc ARGV` run in this process (mmpc.cli.main, what the console script calls): its
    exit status, stdout and stderr. Saves an interpreter start and the imports per call; the
    subprocess path itself is covered in tests/test_cli.py."""
    from mmpc import cli as mmpc_cli
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = mmpc_cli.main(list(argv))
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()


def explain(*args):
    """`mmpc run ARGS --explain`: its first line (why gas dynamics is on or off) and the
    stages, one a line."""
    code, out, err = cli("run", *args, "--explain")
    assert code == 0, err
    lines = out.splitlines()
    return lines[0], lines[1:]


def refused_in_one_line(argv, word):
    """The CLI refuses argv with status 2 and one line on stderr that names `word`."""
    code, _, err = cli(*argv)
    assert code == 2, (argv, code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], (argv, err)
    assert "Traceback" not in err


# ---- bookkeeping ---------------------------------------------------------------------------

def booked_mass_error(summary):
    """Largest over materials of |mass - (mass0 - what left through open sides)| / mass0."""
    out = []
    for m in summary["materials"]:
        if m["mass0"] > 0:
            booked = m["mass0"] - sum(m["mass_out"].values())
            out.append(abs(m["mass"] - booked) / m["mass0"])
    return max(out)


# ---- the hand-made line of cells (tests/test_particles.py, tests/test_history.py) ----------

def line(heavy=(1.0, 2.0), n=3, ppc=1, u=1.0, y=(0.0, 1.0), geometry="planar", **part):
    """n unit cells in a row (y: the row's extent; geometry "axisymmetric": y is the radius);
    heavy (on particles) over `heavy` (an interval or a list of them), light grid material
    elsewhere."""
    from mmpc import (Boundaries, Boundary, Control, Everywhere, Grid, IdealGas, Material,
                      Particles, Rect, Region, Scene)
    from mmpc.solver import Solver
    inflow = Boundary("inflow", material="light", rho=1.0, velocity=(u, 0.0))
    spans = heavy if isinstance(heavy, list) else [heavy]
    sc = Scene(grid=Grid(0.0, float(n), y[0], y[1], n, 1, geometry=geometry),
               materials=[Material("light", IdealGas(1.4)), Material("heavy", IdealGas(1.4))],
               regions=[Region(Everywhere(), "light", 1.0, velocity=(u, 0.0))]
               + [Region(Rect(a, b, -1, 2), "heavy", 10.0, velocity=(u, 0.0)) for a, b in spans],
               control=Control(t_end=10.0),
               boundaries=Boundaries(left=inflow, right="outflow", bottom="wall", top="wall"),
               particles=Particles(method=part.pop("method", "mpm"), materials=("heavy",),
                                   ppc=ppc, lattice=(ppc, 1), **part))
    return Solver(sc)


def parts(h):
    """The particles of h sorted by x: centre, width, cell, volume, id, lineage."""
    G, P = h.state.geom.G, h.part
    n = P.n
    o = np.argsort(P.x[:n])
    return [dict(x=P.x[j], wx=P.wx[j], cell=P.pi[j] - G, vol=P.vol[j], id=P.pid[j],
                 lin=P.lin[j]) for j in o]


def no_merge(h):
    """Look at a step's sweeps alone (merging would fit the boxes to their volumes): the
    solver's plan without its merge stage."""
    import dataclasses
    after = tuple(s for s in h.plan.after if s.name != "particles_merge")
    assert len(after) == len(h.plan.after) - 1
    h.plan = dataclasses.replace(h.plan, after=after)


# ---- one cell's merge (tests/test_particles.py, tests/test_reference.py) -------------------

def merge_kernel(x, y, wx, wy, vol, lin, pid=None, vmin=1e-6, nmax=16, e=None, joins=True,
                 rho=2.0, cell=(0.0, 1.0, 0.0, 1.0), rz=False):
    """_pmerge.merge on particles of one material in one cell (x0, x1, y0, y1; cell key 0; in
    r-z y is the radius and the cell's volume its area times the radius of its centre); e:
    their specific energies (default 0, 1, 2, ...: each its own state); joins: step 1b (MPM)."""
    from mmpc import _particles, _pmerge
    from mmpc.particles import ParticleStore
    n = len(x)
    P = ParticleStore(cap=n)
    P.add(x=x, y=y, wx=wx, wy=wy, pk=0, pi=0, mat=0, vol=vol, rho=rho,
          e=np.arange(n) if e is None else e)
    if pid is not None:
        P.pid[:] = pid
    P.lin[:] = lin
    x0, x1, y0, y1 = cell
    cvol = (x1 - x0) * (y1 - y0) * (0.5 * (y0 + y1) if rz else 1.0)
    _pmerge.merge(P.kernel_arrays(), n, _particles.ParticleWork(1, 1, (1, 1)),
                  np.array([x0, x1]), np.array([y0, y1]), np.full((1, 1), cvol), 0.0, vmin,
                  nmax, np.zeros(0, np.int32), rz, joins)
    keep = P.vol > 0
    return {name: getattr(P, name)[keep].copy()
            for name in ("x", "y", "wx", "wy", "vol", "rho", "e", "pid", "lin")} | \
        {"id": P.pid[keep].copy()}
