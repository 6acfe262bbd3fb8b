"""The particle record's fields are declared once (mmpc/particles.py RECORD); every place that
spells them out -- the store, the checkpoint, the kernels' ParticleArrays, the sweep's view and
the operations that copy, move and reorder whole particles -- must name them all, with their
types. A field added to RECORD and forgotten in one place (a daughter that does not inherit it,
a reorder that leaves it behind) fails here, not in a run."""
import dataclasses
import re
from pathlib import Path

import numpy as np

import mmpc
from mmpc.particles import FIELDS, RECORD, SCRATCH, ParticleStore

SRC = Path(mmpc.__file__).parent
CTYPE = {np.float64: "double", np.int32: "int", np.int64: "long"}
# the sweep's view's members besides the record's (_parts.pxd Parts)
VIEW_EXTRA = {"h": "double*", "nh": "Py_ssize_t", "hs": "Py_ssize_t", "key": "int*",
              "fkey": "int", "radial": "bint", "first": "bint"}


def block(path, head):
    """The lines of the block that starts with the line `head` in path, up to the next line
    at the head's indentation or less (blank lines kept)."""
    lines = (SRC / path).read_text().splitlines()
    i = next(k for k, l in enumerate(lines) if l.strip().startswith(head))
    ind = len(lines[i]) - len(lines[i].lstrip())
    out = []
    for l in lines[i + 1:]:
        if l.strip() and len(l) - len(l.lstrip()) <= ind and not l.lstrip().startswith(")"):
            break
        out.append(l)
    return "\n".join(out)


def view_members(axis):
    return {f[2 + axis]: name for name, f in RECORD.items() if f[2 + axis] is not None}


def test_the_store_checkpoint_and_compaction_follow_the_record():
    assert set(FIELDS) | set(SCRATCH) == set(RECORD) and not set(FIELDS) & set(SCRATCH)
    P = ParticleStore(cap=4, history=("peak_pressure",), grid_shape=(1, 2, 2))
    P.add(x=np.zeros(2), y=np.zeros(2), mat=np.zeros(2, np.int32))
    for name, f in RECORD.items():
        assert getattr(P, name).dtype == f.dtype and len(getattr(P, name)) == P.cap
    assert set(P.arrays()) == {f"p_{k}" for k in FIELDS} | {"p_h", "p_hg"}
    P.ensure(10)
    P.keep(np.array([True, False]))
    assert all(len(getattr(P, k)) == P.cap for k in RECORD)


def test_the_kernels_particle_arrays_are_the_record():
    declared = {}
    for line in block("_particles.pxd", "cdef class ParticleArrays").splitlines():
        m = re.match(r"\s*cdef (\w+)\[([^\]]*)\] (.*?)\s*(#.*)?$", line)
        if m:
            for name in m.group(3).split(","):
                declared[name.strip()] = (m.group(1), m.group(2))
    assert declared.pop("h") == ("double", ":, ::1")
    assert declared == {name: (CTYPE[f.dtype], "::1") for name, f in RECORD.items()}
    init = block("_particles.pyx", "def __init__(self, store)")
    assigned = dict(re.findall(r"self\.(\w+) = store\.(\w+)", init))
    assert assigned == {k: k for k in (*RECORD, "h")}


def test_the_sweeps_view_is_the_record_along_and_across():
    members = {}
    for line in block("_parts.pxd", "cdef struct Parts").splitlines():
        m = re.match(r"\s*(\w+\*?) (\w+)", line)
        if m:
            members[m.group(2)] = m.group(1)
    want = {member: CTYPE[RECORD[name].dtype] + "*"
            for axis in (0, 1) for member, name in view_members(axis).items()}
    assert members == want | VIEW_EXTRA
    # parts_view: the x sweep's members under `if axis == 0:`, the y sweep's under `else:`,
    # the common ones after
    pairs = {0: {}, 1: {}, None: {}}
    branch = None
    for line in block("_parts.pxd", "cdef inline Parts parts_view").splitlines():
        if line.strip() in ("if axis == 0:", "else:"):
            branch = 0 if branch is None else 1
            continue
        if not line.startswith("        "):
            branch = None
        pairs[branch].update(re.findall(r"P\.(\w+) = &A\.(\w+)\[0\]", line))
    for axis in (0, 1):
        assert pairs[axis] | pairs[None] == view_members(axis), axis


def test_what_copies_moves_or_reorders_particles_writes_every_field():
    # a daughter (spawn), a particle made from grid-form inflow (from_grid), a block moved
    # down (move_block), the new particles put in line order (reorder_new), the compaction
    # (keep_where)
    members = set(view_members(0)) | {"h", "key"}
    for path, head in (("_transfer.pxd", "cdef inline Py_ssize_t spawn"),
                       ("_transfer.pxd", "cdef inline Py_ssize_t from_grid"),
                       ("_parts.pxd", "cdef inline void move_block"),
                       ("_parts.pxd", "cdef inline void reorder_new")):
        body = block(path, head)
        written = set(re.findall(r"P\.(\w+)\[[^\]]*\] = ", body))
        written |= set(re.findall(r"_permute\(P\.(\w+) ", body))
        assert written >= members - ({"key"} if "reorder" in head else set()), \
            (head, members - written)
    # the store's compaction (ParticleStore.keep) on the kernels' arrays, by the record's names
    body = block("_particles.pyx", "def keep_where")
    written = set(re.findall(r"A\.(\w+)\[[^\]]*\] = ", body))
    assert written == set(RECORD) | {"h"}, set(RECORD) ^ written
    # the merge of two runs into the run's order (parallel.particles.in_order)
    body = block("_particles.pyx", "def merge_runs")
    moved = set(re.findall(r"_merge_column\(&A\.(\w+)\[", body))
    assert moved == set(RECORD) | {"h"}, set(RECORD) ^ moved


def test_the_store_is_put_in_the_run_s_order_by_a_merge_of_two_runs_or_a_sort():
    # over MPI the neighbours' copies come after a rank's own particles: two runs in seq
    # order merged in place (_particles.merge_runs); any other disorder sorted. Every field of
    # the record and the history must follow its particle's seq.
    from mmpc.parallel.particles import COLUMNS, in_order
    rng = np.random.default_rng(1)
    for trial in range(120):
        P = ParticleStore(cap=64, history=("peak_pressure",) if trial % 2 else ())
        n1, n2 = int(rng.integers(0, 40)), int(rng.integers(0, 20))
        seqs = rng.permutation(1000)[:n1 + n2]
        tail = seqs[n1:] if trial % 5 == 0 else np.sort(seqs[n1:])  # (every 5th: a sort)
        seq = np.concatenate([np.sort(seqs[:n1]), tail])
        P.ensure(n1 + n2)
        P.n = n1 + n2
        for name in COLUMNS:
            a = getattr(P, name)
            a[:P.n] = (3 * seq + 1).astype(a.dtype)
        P.seq[:P.n] = seq
        P.h[:, :P.n] = 0.5 * seq
        in_order(P)
        want = np.sort(seq)
        assert np.array_equal(P.seq[:P.n], want), trial
        for name in set(COLUMNS) - {"seq"}:
            a = getattr(P, name)
            assert np.array_equal(a[:P.n], (3 * want + 1).astype(a.dtype)), (trial, name)
        assert np.array_equal(P.h[:, :P.n], np.broadcast_to(0.5 * want, (P.nh, P.n)))


def test_the_store_keeps_the_run_s_order_and_the_seeding_makes_its_keys_in_order():
    # a run over MPI puts each rank's particles in the one process's store order (seq) and
    # numbers the seeded particles by the seeding's keys (docs/decisions.md, "Particles over
    # MPI"): both rest on one process keeping its store in seq order (compaction keeps the
    # order, a sweep appends what it makes with ids from next_id on, a merge keeps seq while
    # it may hand over the id) and on the seeding making its particles in key order
    from helpers import prepare
    from mmpc.seeding import seed
    from mmpc.solver import Solver
    handed = {}
    for name, params in (("cross", dict(nx=50, ny=50, t_end=1.0)),
                         ("blast", dict(nx=30, ny=30, ppc=4, t_end=10.0,
                                        history="peak_pressure")),
                         ("vortex", dict(nx=30, ny=30, t_end=0.2))):
        case = prepare(name, "mpm", **params)
        swapped = []

        def check(solver):
            P = solver.part
            seq, pid = P.seq[:P.n], P.pid[:P.n]
            assert np.all(seq[1:] > seq[:-1]) and seq[-1] < P.next_id, (name, solver.state.step)
            swapped.append(np.count_nonzero(seq != pid))
        from mmpc import run
        run(case.scene, method=case.method, on_step=check)
        handed[name] = max(swapped)
        # the seeding, and the same with the particle materials named in the other order (the
        # keys follow the order they are seeded in, not the scene's material indices)
        spec = case.scene.particles
        for mats in (spec.materials, spec.materials[::-1]):
            scene = dataclasses.replace(case.scene,
                                        particles=dataclasses.replace(spec, materials=mats))
            S = Solver(scene)
            store = ParticleStore(grid_shape=(len(scene.materials),) + S.state.rho.shape)
            keys = seed(scene, S.state, store, S.setup.pmats, spec.ppc, spec.lattice,
                        spec.nmax)
            assert len(keys) == store.n > 0 and np.all(np.diff(keys) >= 0), (name, mats)
            assert np.array_equal(store.pid[:store.n], np.arange(store.n))
    assert handed["vortex"] > 0 and handed["blast"] > 0, handed  # merges hand ids over
