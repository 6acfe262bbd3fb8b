"""The Lagrangian history variables (mmpc.history) of the particles and of their grid copy."""
from __future__ import annotations

import numpy as np

from .. import _particles, _plagrange
from ..history import parse
from ..state import cell_pressure


def kernel_codes(entries):
    """The declared variables' kernel switches (_plagrange.History, by the rule's name in
    upper case) and combine flags (1 = max)."""
    parsed = [parse(e) for e in entries]
    return (np.array([int(_plagrange.History[n.upper()]) for n, _ in parsed], np.int32),
            np.array([c == "max" for _, c in parsed], np.int32))


def init(solver):
    """History at t = 0: peaks from the initial state, burn 0, origins the positions; the grid
    copy from each material's cell state (0 where the material is absent). State.p0: the
    pressure field a run without gas dynamics uses (it never changes)."""
    s, P, c = solver.state, solver.part, solver.setup
    NONE = _particles.NO_VALUE
    n = P.n
    pc = cell_pressure(s, solver.scene)
    for v, name in enumerate(P.history):
        P.h[v, :n] = {"burn_fraction": 0.0, "origin_x": P.x[:n],
                      "origin_y": P.y[:n]}.get(name, NONE)
        if name.startswith("peak_"):
            P.hg[v] = NONE
        else:
            P.hg[v] = 0.0
        if name in ("origin_x", "origin_y"):
            g = s.geom
            X, Y = np.meshgrid(g.xc, g.yc)
            P.hg[v] = (X if name == "origin_x" else Y)[None]
    _plagrange.history(c.hist_codes, P.kernel_arrays(), n, c.eosp, pc, 0.0, c.burn)
    NY, NX = s.rho.shape
    _plagrange.history_grid(c.hist_codes, P.hg, s.vf, s.rho_m, s.e_m, c.eosp, pc,
                            np.zeros((NY, NX), np.int32), c.is_pmat, 0.0, c.burn, 0, NY, 0, NX)
    P.hg[P.hg == NONE] = 0.0
    s.p0 = pc


def update(solver, dt, first):
    """The Lagrangian update of the history variables: particles from their own state, the
    grid copy where a particle material is in grid form; the cell pressure is the one the
    step's PdV work used."""
    s, P, c = solver.state, solver.part, solver.setup
    pc = s.p if c.gas else s.p0
    _plagrange.history(c.hist_codes, P.kernel_arrays(), P.n, c.eosp, pc, dt, c.burn)
    if solver.scene.particles.coverage == "band":
        _plagrange.history_grid(c.hist_codes, P.hg, s.vf, s.rho_m, s.e_m, c.eosp, pc, s.pband,
                                c.is_pmat, dt, c.burn, *c.cells)
