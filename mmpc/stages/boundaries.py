"""The halo refreshes: the bodies of the plan's halo stages (`halo_cells`, `halo_nodes`, ...:
each names the fields it refreshes) and the physical boundaries' fill they use (Halos). The
side modes (wall mirror, inflow values, zero-gradient copy, a pressure side's p) are set once
from the scene (the kernels are in _halo.pyx)."""
from __future__ import annotations

import numpy as np

from .. import _halo
from ..scene import Scene, pressure
from ..parallel.exchange import exchange_parts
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
    one process). One refresh takes any cell fields, the node velocity's components and face
    arrays together: the x sides first over the block's rows (the neighbours' layers exchanged
    in one message each way, mmpc/parallel; the domain's sides filled), then the y sides over
    the whole width, ghosts included, likewise (corners: the diagonal neighbour's, or the
    fill's, as one process makes them)."""

    def __init__(self, scene: Scene, domain):
        cell, node = halo_modes(scene)
        self.domain = domain
        self.G = ghosts(scene)
        self.cell = {f: _phases(v, domain.physical, _halo.CellMode.CELL_SKIP)
                     for f, v in cell.items()}
        self.node = {c: _phases(v, domain.physical, _halo.NodeMode.NODE_SKIP)
                     for c, v in node.items()}
        self.nmat = len(scene.materials)

    def refresh(self, state=None, fields=(), cells=None, velocity=None, nodes=None, faces=()):
        """The cell fields named (rho, e, p, q; vf, rho_m, e_m: every material's) of state
        around the cell ranges cells = (k0, k1, i0, i1); a node velocity's two components
        (velocity: (ux, uy)) around the node ranges; faces: (array, axis) pairs of a sweep's
        face arrays (the neighbours' values on the G faces beyond each edge along the axis,
        every line, and on the ghost lines beyond the edges across it; a domain side keeps
        what the sweep made there)."""
        d, G = self.domain, self.G
        parts = {"x": [], "y": []}
        fills = []  # (kernel, array, modes, ranges)
        if fields:
            arrays = []
            for f in fields:
                if f in MATERIAL_FIELDS:
                    for m in range(self.nmat):
                        arrays.append(getattr(state, f)[m])
                        fills.append((_halo.halo_cells, arrays[-1], self.cell[(f, m)], cells))
                else:
                    arrays.append(getattr(state, f))
                    fills.append((_halo.halo_cells, arrays[-1], self.cell[f], cells))
            parts["x"].append((arrays, cells, False))
            parts["y"].append((arrays, cells, False))
        if velocity is not None:
            ux, uy = velocity
            parts["x"].append(([ux, uy], nodes, True))
            parts["y"].append(([ux, uy], nodes, True))
            fills += [(_halo.halo_nodes, ux, self.node["ux"], nodes),
                      (_halo.halo_nodes, uy, self.node["uy"], nodes)]
        ny, nx = (state.geom.ny, state.geom.nx) if faces else (0, 0)
        for a, axis in faces:
            if axis == "x":
                parts["x"].append(([a], (0, a.shape[0], G, G + nx + 1), True))
                parts["y"].append(([a], (G, G + ny, 0, a.shape[1]), False))
            else:
                parts["x"].append(([a], (G, G + ny + 1, G, G + nx), False))
                parts["y"].append(([a], (G, G + ny + 1, 0, a.shape[1]), True))
        for j, axis in enumerate(("x", "y")):
            exchange_parts(d.cart, d.neighbours, parts[axis], axis, G)
            for kernel, a, modes, rng in fills:
                kernel(a, modes[j], modes[2], *rng, G)

    def fill_cells(self, state, fields, cells):
        """The cell fields named around the cell ranges (refresh)."""
        self.refresh(state, fields, cells)

    def fill_nodes(self, ux, uy, nodes):
        """A node velocity's two components around the node ranges (refresh)."""
        self.refresh(velocity=(ux, uy), nodes=nodes)


MATERIAL_FIELDS = ("vf", "rho_m", "e_m")


def refresh(solver, dt, first, cells=(), velocity=None, faces=()):
    """The body of a halo stage (stages.halo): the state's cell fields named; velocity: the
    node velocity, "state" (ux, uy) or "new" (the step's ux1, uy1, in the workspace); faces:
    the workspace's face arrays named with their sweep's axis ((name, axis) pairs); all in one
    refresh (Halos.refresh)."""
    holder = solver.ws if velocity == "new" else solver.state
    vel = None if velocity is None else (
        (holder.ux1, holder.uy1) if velocity == "new" else (holder.ux, holder.uy))
    solver.halos.refresh(solver.state, cells, solver.setup.cells, vel, solver.setup.nodes,
                         [(getattr(solver.ws, f), axis) for f, axis in faces])
