"""The halo refresh, in one place: every stage that changes cells or nodes calls Halos, timed as
the stage `boundaries`. The side modes (wall mirror, inflow values, zero-gradient copy, a
pressure side's p) are set once from the scene (the kernels are in _halo.pyx)."""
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
    """Refreshes the ghost layers of named cell fields (per material: (name, m)) and of node
    velocities. The one place a decomposed grid exchanges its halos with its neighbours."""

    def __init__(self, scene: Scene, state, timer):
        self.cell, self.node = halo_modes(scene)
        self.state = state
        self.timer = timer
        nm = len(scene.materials)
        multi = nm > 1 or scene.particles.active
        # the per-material fields (with one material and no particles they are views of rho, e)
        self.mat_fields = ([(f, m) for m in range(nm) for f in ("vf", "rho_m", "e_m")]
                           if multi else [])

    def cells(self, *fields):
        s = self.state
        with self.timer("boundaries"):
            for f in fields:
                modes, vals = self.cell[f]
                a = getattr(s, f[0])[f[1]] if isinstance(f, tuple) else getattr(s, f)
                _halo.halo_cells(a, modes, vals, G)

    def materials(self, *names):
        """The per-material fields of these names (all of vf, rho_m, e_m by default)."""
        return [f for f in self.mat_fields if not names or f[0] in names]

    def nodes(self, ux, uy):
        with self.timer("boundaries"):
            _halo.halo_nodes(ux, self.node["ux"][0], self.node["ux"][1], G)
            _halo.halo_nodes(uy, self.node["uy"][0], self.node["uy"][1], G)
