"""The fixed rectilinear grid: coordinates and geometry factors, ghosts included.

Layout (see _lagrange.pyx): C-ordered [k, i] arrays with G ghost layers.
"""
from __future__ import annotations

import numpy as np

G = 2  # ghost layers


class Geometry:
    """Coordinates and the 1D geometry factors of the fixed rectilinear grid, ghosts included."""

    def __init__(self, grid):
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
        self.vol = self.dyc[:, None] * self.rc[:, None] * self.dxc[None, :]
        self.interior = (slice(G, G + grid.ny), slice(G, G + grid.nx))
        self.interior_nodes = (slice(G, G + grid.ny + 1), slice(G, G + grid.nx + 1))

    @property
    def shape(self):
        return (self.ny + 2 * G, self.nx + 2 * G)
