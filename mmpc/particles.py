"""The particle store: a struct of arrays that grows and compacts without Python loops (seeded
by mmpc/seeding.py)."""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from . import _particles


class Field(NamedTuple):
    """One field of the particle record."""
    dtype: type
    state: bool             # run state (a checkpoint holds it), else the step's scratch
    along_x: Optional[str]  # its member of the sweep's view (mmpc/_parts.pxd, Parts) in the x
    along_y: Optional[str]  # sweep, in the y sweep (None: not in that sweep's view)
    meaning: str


# The particle record, declared once. The store's arrays, the checkpoint's, the compaction's
# (FIELDS and SCRATCH, below) are made from it; the kernels' ParticleArrays (_particles.pxd,
# _particles.pyx), the sweep's view of the particles (_parts.pxd, Parts and parts_view) and what
# copies, moves or reorders whole particles there (_transfer.pxd spawn, from_grid; _parts.pxd
# move_block, reorder_new) spell it out, and tests/test_record.py fails if one of them disagrees.
# Beside the record: the history h (nh x capacity) and its grid copy hg (ParticleStore).
RECORD = {
    "x": Field(np.float64, True, "s", "o", "the centre of the box the particle stands for, x"),
    "y": Field(np.float64, True, "o", "s", "its centre, y (docs/method.md, \"Particles as boxes\")"),
    "wx": Field(np.float64, True, "ws", "wo", "the box's width along x"),
    "wy": Field(np.float64, True, "wo", "ws", "its width along y"),
    "sx": Field(np.float64, False, None, "st", "the box's strain along x in the step's "
                                               "Lagrangian stage (made by the move)"),
    "sy": Field(np.float64, False, "st", None, "along y (the first sweep reads the one across)"),
    "pk": Field(np.int32, True, "pb", "pa", "the cell's row (ghost-layer indices, as the grid)"),
    "pi": Field(np.int32, True, "pa", "pb", "the cell's column"),
    "mat": Field(np.int32, True, "mat", "mat", "material"),
    "vol": Field(np.float64, True, "vol", "vol", "volume"),
    "rho": Field(np.float64, True, "rho", "rho", "density"),
    "e": Field(np.float64, True, "e", "e", "specific internal energy"),
    "pid": Field(np.int64, True, "pid", "pid", "id"),
    "lin": Field(np.int64, True, "lin", "lin", "lineage: the original mother's id, -1 for a "
                                               "particle that is nobody's daughter"),
    "seq": Field(np.int64, True, "seq", "seq", "its place in the run's order of particles (the "
                                               "store's order): the id it was made with, kept "
                                               "when a merge gives it another's id"),
}
# the run state of a particle, as checkpoints hold it
FIELDS = {name: f.dtype for name, f in RECORD.items() if f.state}
# the boxes' strain, made by the move and read by the step's first sweep (kept beside the
# particles, since a sweep's splits copy them; never carried from one step to the next, so not
# in a checkpoint)
SCRATCH = {name: f.dtype for name, f in RECORD.items() if not f.state}


class ParticleStore:
    """Particles 0..n-1 live in the first n slots of every array; capacity grows by doubling.
    History variables (mmpc.history) are the rows of h (nh x capacity); hg is their grid copy
    per material and cell (nh x nmat x rows x columns), used where a material is in grid form."""

    def __init__(self, cap=1024, history=(), grid_shape=None):
        self.n = 0
        self.next_id = 0
        self.cap = cap
        from .history import names
        self.history = names(history)  # the variables' names (their combine rules: Solver)
        for name, f in RECORD.items():
            setattr(self, name, np.zeros(cap, f.dtype))
        self.h = np.zeros((len(self.history), cap))
        self.hg = np.zeros((len(self.history),) + tuple(grid_shape or (0, 0, 0)))
        self._kernel = None

    @property
    def nh(self):
        return len(self.history)

    def kernel_arrays(self):
        """The arrays as the kernels take them (_particles.ParticleArrays), made again only
        after ensure() reallocated them."""
        if self._kernel is None:
            self._kernel = _particles.ParticleArrays(self)
        return self._kernel

    def ensure(self, extra: int):
        """Room for `extra` more particles (the splits of one sweep)."""
        need = self.n + extra
        if need <= self.cap:
            return
        cap = max(need, 2 * self.cap)
        for name in (*FIELDS, *SCRATCH):
            a = getattr(self, name)
            b = np.zeros(cap, a.dtype)
            b[:self.n] = a[:self.n]
            setattr(self, name, b)
        h = np.zeros((self.nh, cap))
        h[:, :self.n] = self.h[:, :self.n]
        self.h = h
        self.cap = cap
        self._kernel = None

    def keep(self, mask):
        """Keep the particles where mask (length n) is true, in order (_particles.keep_where:
        every field of the record and the history)."""
        mask = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
        self.n = _particles.keep_where(self.kernel_arrays(), self.n, mask)

    def add(self, h=None, **cols):
        """Append particles (columns of FIELDS but pid, lin, seq); h: their history (nh x
        count)."""
        m = len(cols["x"])
        self.ensure(m)
        for name in FIELDS:
            if name in ("pid", "lin", "seq"):
                continue
            getattr(self, name)[self.n:self.n + m] = cols.get(name, 1.0)
        for name in SCRATCH:
            getattr(self, name)[self.n:self.n + m] = 1.0
        if self.nh:
            self.h[:, self.n:self.n + m] = 0.0 if h is None else h
        self.pid[self.n:self.n + m] = np.arange(self.next_id, self.next_id + m)
        self.seq[self.n:self.n + m] = self.pid[self.n:self.n + m]
        self.lin[self.n:self.n + m] = -1
        self.next_id += m
        self.n += m

    def arrays(self):
        out = {f"p_{name}": getattr(self, name)[:self.n].copy() for name in FIELDS}
        if self.nh:
            out["p_h"] = self.h[:, :self.n].copy()
            out["p_hg"] = self.hg.copy()
        return out

    def load(self, arrays, next_id):
        n = len(arrays["p_x"])
        self.n = 0
        self.ensure(n)
        for name in FIELDS:
            if name == "seq" and "p_seq" not in arrays:  # a checkpoint written before it
                self.seq[:n] = np.arange(n)
                continue
            getattr(self, name)[:n] = arrays[f"p_{name}"]
        if self.nh:
            self.h[:, :n] = arrays["p_h"]
            self.hg[...] = arrays["p_hg"]
        self.n = n
        self.next_id = next_id
