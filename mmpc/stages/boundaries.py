"""The halo refreshes: the bodies of the plan's halo stages (`halo_cells`, `halo_nodes`, ...:
each names the fields it refreshes) and the physical boundaries' fill they use (Halos). The
side modes (wall mirror, inflow values, zero-gradient copy, a pressure side's p) are set once
from the scene (the kernels are in _halo.pyx)."""
from __future__ import annotations

import numpy as np

from .. import _halo
from ..scene import Scene, pressure
from ..parallel.exchange import exchange
from ..geometry import ghosts

SIDES = ("left", "right", "bottom", "top")


def inflow_material(scene: Scene, b):
    return scene.material_index(b.material) if b.material is not None else 0


def halo_modes(scene: Scene):
    """Per field, the (modes, values) of the four sides for the halo kernels (_halo.CellMode,
    NodeMode); per material m the fields vf, rho_m, e_m are keyed (name, m)."""
    nm = len(scene.materials)
    fields = ["rho", "e", "p", "q"] + [(f, m) for m in range(nm) for f in ("vf", "rho_m", "e_m")]
    cell = {f: (np.zeros(4, np.int32), np.zeros(4)) for f in fields}
    node = {c: (np.zeros(4, np.int32), np.zeros(4)) for c in ("ux", "uy")}
    for s, b in enumerate(scene.boundaries.sides()):
        normal = "ux" if s < 2 else "uy"
        tangent = "uy" if s < 2 else "ux"
        if b.reflective:
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_MIRROR
            node[normal][0][s] = _halo.NodeMode.NODE_ODD
            node[tangent][0][s] = _halo.NodeMode.NODE_EVEN
        elif b.kind == "inflow":
            mi = inflow_material(scene, b)
            eos = scene.materials[mi].eos
            vals = dict(rho=b.rho, e=b.e, p=float(pressure(eos, b.rho, b.e)), q=0.0)
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_FIXED
                if isinstance(f, tuple):
                    name, m = f
                    cell[f][1][s] = {"vf": 1.0, "rho_m": b.rho, "e_m": b.e}[name] if m == mi else 0.0
                else:
                    cell[f][1][s] = vals[f]
            for j, c in enumerate(("ux", "uy")):
                node[c][0][s] = _halo.NodeMode.NODE_FIXED
                node[c][1][s] = b.velocity[j]
        else:  # outflow, pressure: zero gradient; a pressure side holds p and no viscosity
            for f in cell:
                cell[f][0][s] = _halo.CellMode.CELL_COPY
            if b.kind == "pressure":
                cell["p"][0][s] = _halo.CellMode.CELL_FIXED
                cell["p"][1][s] = b.pressure
                cell["q"][0][s] = _halo.CellMode.CELL_FIXED
            for c in node:
                node[c][0][s] = _halo.NodeMode.NODE_COPY
    return cell, node


def _phases(modes, physical, skip):
    """A side's (modes, values) split into the two fills around the exchange: x sides (left,
    right), then y sides (bottom, top); a side that is a neighbour's (not physical) and the
    other direction's sides are skipped."""
    m, vals = modes
    x, y = m.copy(), m.copy()
    for s in range(4):
        if not physical[s] or s >= 2:
            x[s] = skip
        if not physical[s] or s < 2:
            y[s] = skip
    return x, y, vals


class Halos:
    """The ghost layers of a block (Setup.cells, Setup.nodes: one rank's, the whole grid's with
    one process): one refresh per field kind (cells, node velocity components). The x sides
    first over the block's rows: the neighbours' layers exchanged (mmpc/parallel), the
    domain's sides filled; then the y sides over the whole width, ghosts included, likewise
    (corners: the diagonal neighbour's, or the fill's, as one process makes them)."""

    def __init__(self, scene: Scene, domain):
        cell, node = halo_modes(scene)
        self.domain = domain
        self.G = ghosts(scene)
        self.cell = {f: _phases(v, domain.physical, _halo.CellMode.CELL_SKIP)
                     for f, v in cell.items()}
        self.node = {c: _phases(v, domain.physical, _halo.NodeMode.NODE_SKIP)
                     for c, v in node.items()}
        self.nmat = len(scene.materials)

    def fill_cells(self, state, fields, cells):
        """The cell fields named (rho, e, p, q; vf, rho_m, e_m: every material's) around the
        cell ranges (k0, k1, i0, i1)."""
        arrays, modes = [], []
        for f in fields:
            if f in MATERIAL_FIELDS:
                for m in range(self.nmat):
                    arrays.append(getattr(state, f)[m])
                    modes.append(self.cell[(f, m)])
            else:
                arrays.append(getattr(state, f))
                modes.append(self.cell[f])
        d = self.domain
        exchange(d.cart, d.neighbours, arrays, cells, "x", False, self.G)
        for a, (x, y, vals) in zip(arrays, modes):
            _halo.halo_cells(a, x, vals, *cells, self.G)
        exchange(d.cart, d.neighbours, arrays, cells, "y", False, self.G)
        for a, (x, y, vals) in zip(arrays, modes):
            _halo.halo_cells(a, y, vals, *cells, self.G)

    def fill_nodes(self, ux, uy, nodes):
        """A node velocity's two components around the node ranges (k0, k1, i0, i1)."""
        d = self.domain
        pairs = ((ux, self.node["ux"]), (uy, self.node["uy"]))
        exchange(d.cart, d.neighbours, [ux, uy], nodes, "x", True, self.G)
        for a, (x, y, vals) in pairs:
            _halo.halo_nodes(a, x, vals, *nodes, self.G)
        exchange(d.cart, d.neighbours, [ux, uy], nodes, "y", True, self.G)
        for a, (x, y, vals) in pairs:
            _halo.halo_nodes(a, y, vals, *nodes, self.G)


MATERIAL_FIELDS = ("vf", "rho_m", "e_m")


def refresh_cells(solver, dt, first, fields):
    """The body of a cell halo stage (stages.halo_cells)."""
    solver.halos.fill_cells(solver.state, fields, solver.setup.cells)


def refresh_nodes(solver, dt, first, fields, new):
    """The body of a node halo stage: the state's velocity (ux, uy) or, new, the step's new
    one (ux1, uy1, in the workspace)."""
    holder = solver.ws if new else solver.state
    solver.halos.fill_nodes(*(getattr(holder, f) for f in fields), solver.setup.nodes)


def refresh_faces(solver, dt, first, field, axis):
    """The body of a face-flux halo stage: the neighbours' values on the G faces beyond each
    edge of the block along `axis` (every line, ghost lines included), and on the ghost lines
    beyond the edges across it (the sweep makes them from what a block holds there, which
    lacks the neighbours' particles; x first, then y over the whole width, so a corner is the
    diagonal block's); the domain's own sides keep what the sweep made."""
    d, a = solver.domain, getattr(solver.ws, field)
    g = solver.state.geom
    ny, nx, G = g.ny, g.nx, g.G
    if axis == "x":
        exchange(d.cart, d.neighbours, [a], (0, a.shape[0], G, G + nx + 1), "x", True, G)
        exchange(d.cart, d.neighbours, [a], (G, G + ny, 0, a.shape[1]), "y", False, G)
    else:
        exchange(d.cart, d.neighbours, [a], (G, G + ny + 1, G, G + nx), "x", False, G)
        exchange(d.cart, d.neighbours, [a], (G, G + ny + 1, 0, a.shape[1]), "y", True, G)
