"""The Cartesian decomposition of the grid into px x py blocks, one per rank: the layout asked
for (--ranks-x / --ranks-y) or chosen, each rank's block and which of its sides are the
domain's. Refusals are SceneErrors (one line), raised identically on every rank."""
from __future__ import annotations

from dataclasses import dataclass

from ..geometry import G, ghosts
from ..scene import Scene, SceneError


def split(n: int, p: int):
    """n cells into p blocks, as equal as they can be (the first n % p one cell longer):
    [(offset, size), ...]."""
    base, extra = divmod(n, p)
    out, off = [], 0
    for j in range(p):
        size = base + (1 if j < extra else 0)
        out.append((off, size))
        off += size
    return out


def thinnest(n: int, p: int, g: int = G) -> int:
    """The smallest block of n cells split p ways (no neighbour, no limit: p == 1, returned
    as g, the ghost layers)."""
    return n // p if p > 1 else g


def choose(nx: int, ny: int, size: int, g: int = G):
    """(px, py) for `size` ranks: every block at least g (the ghost layers) cells wide where it
    has a neighbour;
    of those, the fewest cells in the largest block (balance), then the shortest block
    perimeter (near square: the least halo), then the fewest ranks along x. None if no layout
    fits."""
    best = None
    for px in range(1, size + 1):
        if size % px:
            continue
        py = size // px
        if px > nx or py > ny or thinnest(nx, px, g) < g or thinnest(ny, py, g) < g:
            continue
        bx, by = -(-nx // px), -(-ny // py)
        key = (bx * by, bx + by, px)
        if best is None or key < best[0]:
            best = (key, (px, py))
    return best[1] if best else None


def layout(scene: Scene, size: int, ranks=None):
    """(px, py) for this run of `size` processes: ranks = (px or None, py or None) as asked,
    else chosen. Refused (SceneError, one line) where the run cannot be decomposed so."""
    nx, ny = scene.grid.nx, scene.grid.ny
    px, py = ranks if ranks is not None else (None, None)
    G = ghosts(scene)
    if size > 1 and not scene.effects.remap:
        raise SceneError(f"parallel run: {size} processes, but a pure Lagrangian run (remap "
                         "off) moves one mesh that is not decomposed: run it with one process")
    if size > nx * ny:
        raise SceneError(f"parallel run: {size} processes for {nx} x {ny} = {nx * ny} cells, "
                         f"allowed at most one process per cell")
    given = {"x": px, "y": py}
    if size == 1 and (px or 1) * (py or 1) > 1:
        raise SceneError(f"--ranks-x x --ranks-y: got {px or 1} x {py or 1}, but the run is one "
                         f"process: start it with mpiexec -n {(px or 1) * (py or 1)}")
    if px is not None and py is None:
        if size % px:
            raise SceneError(f"--ranks-x: got {px}, which does not divide the {size} "
                             "processes (mpiexec -n)")
        py = size // px
    elif py is not None and px is None:
        if size % py:
            raise SceneError(f"--ranks-y: got {py}, which does not divide the {size} "
                             "processes (mpiexec -n)")
        px = size // py
    if px is not None:
        if px * py != size:
            raise SceneError(f"--ranks-x x --ranks-y: got {px} x {py} = {px * py}, the run "
                             f"has {size} processes (mpiexec -n)")
        for name, n, p in (("x", nx, px), ("y", ny, py)):
            if p > n or thinnest(n, p, G) < G:
                what = (f"--ranks-{name}: got {p}" if given[name] is not None else
                        f"{p} ranks along {name} (the {size} processes over the --ranks-"
                        f"{'y' if name == 'x' else 'x'} given)")
                raise SceneError(f"{what}: a block of the {n} cells along {name} would be "
                                 f"{n // p} cells wide, thinner than the {G} ghost layers; "
                                 f"allowed at most {max(n // G, 1)}")
        return px, py
    chosen = choose(nx, ny, size, G)
    if chosen is None:
        raise SceneError(f"parallel run: {size} processes cannot split {nx} x {ny} cells "
                         f"into blocks at least {G} cells (the ghost layers) wide; use fewer")
    return chosen


@dataclass(frozen=True)
class Blocks:
    """px x py blocks; rank r = cy * px + cx (MPI's row-major Cartesian order) holds the cells
    [k0, k0 + ny) x [i0, i0 + nx) of the grid (block(r))."""
    px: int
    py: int
    xs: tuple  # per cx: (i0, nx)
    ys: tuple  # per cy: (k0, ny)

    @classmethod
    def of(cls, nx, ny, px, py):
        return cls(px, py, tuple(split(nx, px)), tuple(split(ny, py)))

    def coords(self, rank):
        """(cx, cy) of a rank."""
        cy, cx = divmod(rank, self.px)
        return cx, cy

    def block(self, rank):
        """(k0, i0, ny, nx) of a rank's block (Geometry's block)."""
        cx, cy = self.coords(rank)
        (i0, nx), (k0, ny) = self.xs[cx], self.ys[cy]
        return k0, i0, ny, nx

    def physical(self, rank):
        """Per side (left, right, bottom, top): the domain's own (True) or a neighbour's."""
        cx, cy = self.coords(rank)
        return (cx == 0, cx == self.px - 1, cy == 0, cy == self.py - 1)
