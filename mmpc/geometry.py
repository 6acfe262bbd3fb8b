"""The fixed rectilinear grid: coordinates and geometry factors, ghosts included.

Layout (see _lagrange.pyx): C-ordered [k, i] arrays with G ghost layers: two, or four for the
PPM remap (ghosts()).
"""
from __future__ import annotations

import numpy as np

G = 2  # ghost layers: the donor-cell and second-order remaps read two cells past a face
G_PPM = 4  # the PPM remap's (ghosts())


def ghosts(scene) -> int:
    """The ghost layers a run of the scene keeps: as many as its remap reads past the block's
    edge, so that a block's edge cells see the neighbour's cells as one process sees them.
    PPM reads cells three past a face (the donor's parabola: two each side of the donor) and,
    in the momentum sweep, the node masses two past the donor node of the dual face outside
    the block's first node, which is the third ghost node: its mass needs the fourth ghost
    cell (docs/decisions.md, "PPM over MPI: four ghost layers")."""
    return G_PPM if scene.numerics.remap_order == 3 else G


class Geometry:
    """Coordinates and the 1D geometry factors of the fixed rectilinear grid, ghosts included;
    block = (k0, i0, ny, nx): of the block of the grid's cells [k0, k0 + ny) x [i0, i0 + nx)
    (one rank's, mmpc/parallel), its arrays cut from the whole grid's, so that every
    coordinate and factor is the whole grid's bit for bit. G: its ghost layers (ghosts())."""

    def __init__(self, grid, block=None, *, volumes=True, ghosts=G):
        self.G = G = ghosts
        if block is not None and tuple(block) != (0, 0, grid.ny, grid.nx):
            whole = Geometry(grid, volumes=False, ghosts=G)  # (its 1D factors alone)
            k0, i0, ny, nx = block
            self.nx, self.ny, self.planar = nx, ny, whole.planar
            X, Y = slice(i0, i0 + nx + 2 * G + 1), slice(k0, k0 + ny + 2 * G + 1)
            Xc, Yc = slice(i0, i0 + nx + 2 * G), slice(k0, k0 + ny + 2 * G)
            self.xn, self.yn, self.ry = whole.xn[X].copy(), whole.yn[Y].copy(), whole.ry[Y].copy()
            self.dxc, self.xc = whole.dxc[Xc].copy(), whole.xc[Xc].copy()
            self.dyc, self.yc, self.rc = whole.dyc[Yc].copy(), whole.yc[Yc].copy(), whole.rc[Yc].copy()
            # (the whole grid's product, factor by factor: its cells' volumes bit for bit,
            # without the whole grid's array on every rank)
            self.vol = self.volumes()
            self.origin = (k0, i0)
            self.interior = (slice(G, G + ny), slice(G, G + nx))
            self.interior_nodes = (slice(G, G + ny + 1), slice(G, G + nx + 1))
            return
        self.nx, self.ny = grid.nx, grid.ny
        self.planar = grid.geometry == "planar"
        dx, dy = grid.dx, grid.dy
        # node coordinates, ghosts extended with the boundary cell width (mirror images)
        self.xn = grid.x0 + dx * np.arange(-G, grid.nx + G + 1, dtype=float)
        self.yn = grid.y0 + dy * np.arange(-G, grid.ny + G + 1, dtype=float)
        self.xn[G + grid.nx] = grid.x1  # land the far side exactly
        self.yn[G + grid.ny] = grid.y1
        self.dxc = np.diff(self.xn)
        self.dyc = np.diff(self.yn)
        self.xc = 0.5 * (self.xn[1:] + self.xn[:-1])
        self.yc = 0.5 * (self.yn[1:] + self.yn[:-1])
        if self.planar:
            self.ry = np.ones_like(self.yn)
            self.rc = np.ones_like(self.yc)
        else:
            # mirror-symmetric about the axis: |y| (volume per radian = dx dy rc)
            self.ry = np.abs(self.yn)
            self.rc = 0.5 * (np.abs(self.yn[1:]) + np.abs(self.yn[:-1]))
        self.vol = self.volumes() if volumes else None
        self.origin = (0, 0)  # the block's first cell (k, i) in the whole grid
        self.interior = (slice(G, G + grid.ny), slice(G, G + grid.nx))
        self.interior_nodes = (slice(G, G + grid.ny + 1), slice(G, G + grid.nx + 1))

    def volumes(self):
        """The cells' volumes (per radian in r-z), ghosts included: dy r dx."""
        return self.dyc[:, None] * self.rc[:, None] * self.dxc[None, :]

    @property
    def shape(self):
        return (self.ny + 2 * self.G, self.nx + 2 * self.G)
