"""The halo refreshes: the bodies of the plan's halo stages (`halo_cells`, `halo_nodes`, ...:
each names the fields it refreshes) and the physical boundaries' fill they use (Halos). The
side modes (wall mirror, inflow values, zero-gradient copy, a pressure side's p) are set once
from the scene (the kernels are in _halo.pyx)."""
from __future__ import annotations

import numpy as np

from .. import _halo
from ..scene import Scene, pressure
from ..state import G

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


class Halos:
    """The physical boundaries' ghost layers: one fill per field kind (cells, node velocity
    components), each over the index ranges of the block it fills around (Setup.cells,
    Setup.nodes: the whole grid here; a decomposed grid would exchange its neighbours' layers
    first and fill only the sides that are the domain's)."""

    def __init__(self, scene: Scene):
        self.cell, self.node = halo_modes(scene)
        self.nmat = len(scene.materials)

    def fill_cells(self, state, fields, cells):
        """The cell fields named (rho, e, p, q; vf, rho_m, e_m: every material's) around the
        cell ranges (k0, k1, i0, i1)."""
        for f in fields:
            if f in MATERIAL_FIELDS:
                for m in range(self.nmat):
                    modes, vals = self.cell[(f, m)]
                    _halo.halo_cells(getattr(state, f)[m], modes, vals, *cells, G)
            else:
                modes, vals = self.cell[f]
                _halo.halo_cells(getattr(state, f), modes, vals, *cells, G)

    def fill_nodes(self, ux, uy, nodes):
        """A node velocity's two components around the node ranges (k0, k1, i0, i1)."""
        _halo.halo_nodes(ux, self.node["ux"][0], self.node["ux"][1], *nodes, G)
        _halo.halo_nodes(uy, self.node["uy"][0], self.node["uy"][1], *nodes, G)


MATERIAL_FIELDS = ("vf", "rho_m", "e_m")


def refresh_cells(solver, dt, first, fields):
    """The body of a cell halo stage (stages.halo_cells)."""
    solver.halos.fill_cells(solver.state, fields, solver.setup.cells)


def refresh_nodes(solver, dt, first, fields, new):
    """The body of a node halo stage: the state's velocity (ux, uy) or, new, the step's new
    one (ux1, uy1, in the workspace)."""
    holder = solver.ws if new else solver.state
    solver.halos.fill_nodes(*(getattr(holder, f) for f in fields), solver.setup.nodes)
