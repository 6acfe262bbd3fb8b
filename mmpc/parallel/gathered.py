"""The whole grid's state on rank 0 at the end of a run over MPI, each field gathered from the
ranks when it is first read (Domain.analysed): the case's analysis and a monitor read the
fields they use, and rank 0 holds those alone (docs/decisions.md, "Runs over MPI", End)."""
from __future__ import annotations

import numpy as np

from ..geometry import Geometry, ghosts
from ..state import State
from .domain import (MATERIAL_FIELDS, NODE_FIELDS, WholeRun, field_arrays, gathered_names,
                     run_books)
from .particles import gathered


class WholeGeometry(Geometry):
    """The whole grid's geometry, its cells' volumes made when first read (Geometry.volumes)."""

    def __init__(self, grid, G):
        super().__init__(grid, volumes=False, ghosts=G)
        del self.vol

    def __getattr__(self, name):
        if name != "vol":
            raise AttributeError(name)
        self.vol = self.volumes()
        return self.vol


class Gathered(State):
    """A State of the whole grid whose fields (gathered_names) are gathered when first read:
    rank 0 names the field to every rank (they wait in Domain.analysed) and receives each
    block's. Everything else (t, step, the books with the ranks' floor sums) is at hand. Once
    the analysis is over (`close`), a field not read by then is refused: the other ranks no
    longer wait."""

    def __init__(self, domain, state, floor):  # (no State.__init__: nothing is allocated)
        self.geom = WholeGeometry(domain.scene.grid, ghosts(domain.scene))
        self.mesh_xy = None
        self.nmat = state.nmat
        self.t, self.step, self.dt_prev = state.t, state.step, state.dt_prev
        self.books = run_books(state, floor)
        self._domain, self._block = domain, state
        self._names = gathered_names(state)

    def close(self):
        self._domain = None

    def __getattr__(self, name):
        if name.startswith("_") or name not in self._names and \
                name not in MATERIAL_FIELDS:
            raise AttributeError(name)
        if name in MATERIAL_FIELDS and self.nmat == 1:  # the cells' own, as State holds them
            a = np.ones((1,) + self.geom.shape) if name == "vf" else \
                getattr(self, "rho" if name == "rho_m" else "e")[None]
            setattr(self, name, a)
            return a
        if self._domain is None:
            raise RuntimeError(f"the whole grid's {name} is gathered only while the analysis "
                               "or monitor runs (Domain.analysed)")
        NY, NX = self.geom.shape
        shape = (NY + 1, NX + 1) if name in NODE_FIELDS else (NY, NX)
        if name in MATERIAL_FIELDS:
            shape = (self.nmat,) + shape
        setattr(self, name, np.zeros(shape, np.int32 if name == "pband" else float))
        self._domain.cart.bcast(name, root=0)
        self._domain._gather_field(self._block, name, field_arrays(self, name, sent=False))
        return getattr(self, name)


class LazyRun(WholeRun):
    """The whole run on rank 0 over a Gathered state: the particles, too, gathered when first
    read (every rank then sends its own: parallel.particles.gathered)."""

    def __init__(self, solver, state):  # (no WholeRun.__init__: part is read when asked)
        self._solver = solver
        self.state = state
        self._part = UNREAD

    @property
    def part(self):
        if self._part is UNREAD:
            self._part = None
            if self._solver.part is not None:
                if self.state._domain is None:
                    raise RuntimeError("the run's particles are gathered only while the "
                                       "analysis or monitor runs (Domain.analysed)")
                self._solver.domain.cart.bcast(PARTICLES, root=0)
                self._part = gathered(self._solver)
        return self._part


UNREAD = object()
PARTICLES = "(particles)"  # the name rank 0 sends for the particles (no field's name)
