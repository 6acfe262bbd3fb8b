"""The whole grid's state on rank 0 at the end of a run over MPI, each field gathered from the
ranks when it is first read (Domain.analysed): the case's analysis and a monitor read the
fields they use, and rank 0 holds those alone (docs/decisions.md, "Runs over MPI", End)."""
from __future__ import annotations

import copy

import numpy as np

from ..geometry import Geometry, ghosts
from ..state import State
from .domain import MATERIAL_FIELDS, gathered_names


class WholeGeometry(Geometry):
    """The whole grid's geometry, its cells' volumes made when first read (as Geometry makes
    them: the same product)."""

    def __init__(self, grid, G):
        super().__init__(grid, volumes=False, ghosts=G)
        del self.vol

    def __getattr__(self, name):
        if name != "vol":
            raise AttributeError(name)
        self.vol = self.dyc[:, None] * self.rc[:, None] * self.dxc[None, :]
        return self.vol


class Gathered(State):
    """A State of the whole grid whose fields (gathered_names) are gathered when first read:
    rank 0 names the field to every rank (they wait in Domain.analysed) and receives each
    block's. Everything else (t, step, the books with the ranks' floor sums) is at hand."""

    def __init__(self, domain, state, floor):  # (no State.__init__: nothing is allocated)
        scene = domain.scene
        self.geom = WholeGeometry(scene.grid, ghosts(scene))
        self.mesh_xy = None
        self.nmat = state.nmat
        self.t, self.step, self.dt_prev = state.t, state.step, state.dt_prev
        self.books = copy.deepcopy(state.books)
        self.books.ke_floor_added = floor
        self._domain, self._block = domain, state
        self._names = gathered_names(state)
        self.fetched = []  # the fields gathered, in the order they were read

    def __getattr__(self, name):
        if name.startswith("_") or name not in self._names and \
                name not in MATERIAL_FIELDS:
            raise AttributeError(name)
        if name in MATERIAL_FIELDS and self.nmat == 1:  # the cells' own, as State holds them
            a = np.ones((1,) + self.geom.shape) if name == "vf" else \
                getattr(self, "rho" if name == "rho_m" else "e")[None]
            setattr(self, name, a)
            return a
        NY, NX = self.geom.shape
        shape = (NY + 1, NX + 1) if name in ("ux", "uy") else (NY, NX)
        if name in MATERIAL_FIELDS:
            shape = (self.nmat,) + shape
        a = np.zeros(shape, np.int32 if name == "pband" else float)
        self._domain.cart.bcast(name, root=0)
        into = [a[m] for m in range(self.nmat)] if name in MATERIAL_FIELDS else [a]
        self._domain._gather_field(self._block, name, into)
        self.fetched.append(name)
        setattr(self, name, a)
        return a

