"""A plain NumPy/Python reference of the particle rules of docs/method.md, "Particles as boxes":
one face's transfer of the monotone particle method ("Sweep", steps 1-3) and the merge of one
cell's particles ("Merging", steps 1, 1b, 2, 3). Written from the doc, not from the kernels
(mmpc/_transfer.pxd, mmpc/_psweep.pyx, mmpc/_pmerge.pyx), one function per rule, for
tests/test_reference.py to hold the kernels against on hand-made cells. No speed concern.

Boxes are `Box` records (edges x0 < x1, y0 < y1; volume, density, energy; id and lineage).
The face transfer is along x towards +x (a flux towards -x is its mirror image; the y sweep is
the same rules with x and y exchanged) and planar along the sweep (along the axial direction of
r-z too: a box's measure along z is its length); the merge supports r-z (volume = area x the
radius of the centre)."""
from __future__ import annotations

import dataclasses
import math
from typing import List

import numpy as np

# Round-off tolerances the method names (docs/method.md, "Merging"; the sweep's SLIVER is the
# kernels' round-off rule for a flux, mmpc/_transfer.pxd)
SLIVER = 1e-12   # a share within this of a box's volume is all of it; a flux left below this
#                  of F is round-off, not a volume to fill
BOX_TOL = 1e-12  # step 1: the moments' box has the pieces' area to this (relative)
SAME = 1e-9      # step 1b: two states within this (relative) are one state
SNAP = 1e-8      # step 1b: edges closer than this of the cell are one edge
FULL = 1e-9      # step 3: a box whose area is its volume to this keeps its shape


@dataclasses.dataclass
class Box:
    x0: float
    x1: float
    y0: float
    y1: float
    vol: float
    rho: float = 1.0
    e: float = 0.0
    pid: int = 0
    lin: int = -1  # -1: nobody's daughter

    @property
    def cx(self):
        return 0.5 * (self.x0 + self.x1)

    @property
    def cy(self):
        return 0.5 * (self.y0 + self.y1)

    @property
    def wx(self):
        return self.x1 - self.x0

    @property
    def wy(self):
        return self.y1 - self.y0

    @property
    def area(self):
        return self.wx * self.wy

    @property
    def mass(self):
        return self.rho * self.vol

    @property
    def root(self):
        """The lineage: the original mother's id."""
        return self.lin if self.lin >= 0 else self.pid

    def moved(self, dx):
        return dataclasses.replace(self, x0=self.x0 + dx, x1=self.x1 + dx)

    def at(self, cx, wx, vol):
        """This box's state and across extent, centred at cx along x with width wx, volume vol."""
        return dataclasses.replace(self, x0=cx - 0.5 * wx, x1=cx + 0.5 * wx, vol=vol)


def from_centre(x, y, wx, wy, vol, **kw):
    return Box(x - 0.5 * wx, x + 0.5 * wx, y - 0.5 * wy, y + 0.5 * wy, vol, **kw)


def table(boxes):
    """The boxes as an array of rows (x0, x1, y0, y1, vol, rho, e), sorted: what the tests
    compare. Sorted by the values rounded to 1e-9, so that two rows whose x0 differ by
    round-off only are ordered by what follows (the same order for two sets equal to
    round-off)."""
    rows = np.array([(b.x0, b.x1, b.y0, b.y1, b.vol, b.rho, b.e) for b in boxes],
                    dtype=float).reshape(-1, 7)
    key = np.round(rows, 9)
    return rows[np.lexsort(key.T[::-1])]


# ---- Sweep: one face (docs/method.md, "Sweep", steps 1-3) ---------------------------------

@dataclasses.dataclass
class Transfer:
    """What one face did: the donor's boxes left (`left`), the acceptor's new boxes (`made`:
    daughters, slabs and boxes gone over whole), the grid material's volume over the face."""
    left: List[Box]
    made: List[Box]
    grid: float

    @property
    def volume(self):
        """All the face took (docs/method.md: a face takes exactly its volume flux)."""
        return self.grid + sum(b.vol for b in self.made)

    @property
    def particle_mass(self):
        return sum(b.mass for b in self.made)

    @property
    def particle_moment(self):
        """Σ V x of the particles over the face."""
        return sum(b.vol * b.cx for b in self.made)


def _inside(c, lo, hi):
    return min(max(c, lo), hi)


def unfilled(R, F):
    """What is left of the flux F to fill: R, or 0 if it is only round-off of F."""
    return R if R > SLIVER * F else 0.0


def part_beyond(box, edge):
    """Step 1: the volume of the box's part beyond the face at `edge` (its volume times the
    share of its length beyond; the whole box if it lies wholly beyond, 0 if it does not reach
    over). The first sweep's strain across is 1 in the hand-made cells (uniform velocity)."""
    if box.x1 <= edge:
        return 0.0
    if box.x0 >= edge:
        return box.vol
    return box.vol * (box.x1 - edge) / box.wx


def shares(offers, F, grid_in_donor):
    """Step 1: what each box gives of the flux F. The parts beyond fill it: if they offer more
    than F, each gives the same share of its part (pro rata); if less and the donor holds no
    grid material, each gives as much more (the same factor), up to all of itself
    (face_transfer holds each share to its box's volume)."""
    S = sum(offers)
    if S <= 0.0:
        return [0.0] * len(offers)
    if S > F * (1.0 + SLIVER):
        return [o * F / S for o in offers]  # pro rata
    if not grid_in_donor and S < F:
        return [o * F / S for o in offers]  # as much more
    return list(offers)


def give_leading(box, v, acceptor):
    """Step 1: volume v of the box goes over as its leading part: the box is cut at the point
    that leaves it the rest of its volume (planar: lengths in proportion to volumes), the
    leading piece a daughter in the acceptor with its centre kept inside it, the rest stays.
    Returns (rest or None, daughter)."""
    if v >= box.vol * (1.0 - SLIVER):
        return None, box  # all of it: over whole, where it is
    c = box.x0 + box.wx * (box.vol - v) / box.vol
    lead = box.at(_inside(0.5 * (c + box.x1), *acceptor), box.x1 - c, v)
    lead.lin = box.root
    rest = dataclasses.replace(box, x1=c, vol=box.vol - v)
    return rest, lead


def grid_fill(R, grid_volume):
    """Step 2: the donor's grid material by the concentration method (one grid material in the
    hand-made cells: it is every class there is and takes what is left, up to what it holds)."""
    return min(R, grid_volume)


def slab_from_nearest(boxes, need, edge, donor, acceptor):
    """Step 3, once: the donor box whose leading end is nearest the face gives a slab of its
    leading side with the volume needed, put against the face in the acceptor; what is left of
    it steps back by as much as keeps the pair's first moment (its centre inside the donor).
    A box no larger than what is needed goes over whole, where it is.
    Returns (the boxes left, the box made, its volume)."""
    k = min(range(len(boxes)), key=lambda i: abs(boxes[i].x1 - edge))
    box = boxes[k]
    others = boxes[:k] + boxes[k + 1:]
    if box.vol <= need * (1.0 + SLIVER):
        return others, box, box.vol
    c = box.x0 + box.wx * (box.vol - need) / box.vol
    w = box.x1 - c
    old, new = 0.5 * (c + box.x1), edge + 0.5 * w
    slab = box.at(_inside(new, *acceptor), w, need)
    slab.lin = box.root
    rest_vol = box.vol - need
    rest_c = 0.5 * (box.x0 + c) - need * (new - old) / rest_vol
    rest = box.at(_inside(rest_c, *donor), c - box.x0, rest_vol)
    return others + [rest], slab, need


def face_transfer(boxes, F, edge, donor, acceptor, grid_volume=0.0):
    """One face's MPM transfer (docs/method.md, "Sweep", 1-3) of the flux F > 0 towards +x out
    of the donor [donor] holding `boxes` (one particle material) and grid_volume of one grid
    material, into the acceptor [acceptor]."""
    offers = [part_beyond(b, edge) for b in boxes]
    given = shares(offers, F, grid_volume > 0.0)
    left, made, R = [], [], F
    for b, v in zip(boxes, given):
        v = min(v, b.vol)
        if v <= 0.0:
            left.append(b)
            continue
        rest, lead = give_leading(b, v, acceptor)
        made.append(lead)
        if rest is not None:
            left.append(rest)
        R -= v
    R = unfilled(max(R, 0.0), F)
    grid = grid_fill(R, grid_volume)
    R = unfilled(R - grid, F)
    while R > 0.0 and left:
        left, b, v = slab_from_nearest(left, R, edge, donor, acceptor)
        made.append(b)
        R = R - v if R - v > 0.0 else 0.0
    return Transfer(left, made, grid)


# ---- Merging: one cell (docs/method.md, "Merging", steps 1, 1b, 2, 3) ----------------------

@dataclasses.dataclass
class Cell:
    x0: float
    x1: float
    y0: float
    y1: float
    rz: bool = False

    def volume(self):
        a = (self.x1 - self.x0) * (self.y1 - self.y0)
        return a * 0.5 * (self.y0 + self.y1) if self.rz else a


def measure(box, rz):
    """A box's volume by its shape: its area, times the radius of its centre in r-z."""
    return box.area * box.cy if rz else box.area


def moments_box(boxes):
    """The box of the union's moments: centred at the volume-weighted centroid (Σ V x kept),
    widths from the area-weighted second moments about the area's centroid. Returns
    (cx, cy, wx, wy)."""
    A = sum(b.area for b in boxes)
    V = sum(b.vol for b in boxes)
    ax = sum(b.area * b.cx for b in boxes) / A
    ay = sum(b.area * b.cy for b in boxes) / A
    vxx = sum(b.area * (b.cx ** 2 + b.wx ** 2 / 12) for b in boxes) / A - ax ** 2
    vyy = sum(b.area * (b.cy ** 2 + b.wy ** 2 / 12) for b in boxes) / A - ay ** 2
    cx = sum(b.vol * b.cx for b in boxes) / V
    cy = sum(b.vol * b.cy for b in boxes) / V
    return cx, cy, math.sqrt(12 * max(vxx, 0.0)), math.sqrt(12 * max(vyy, 0.0))


def joined(boxes, keeper):
    """One particle of the boxes: the box of their moments; mass, energy, volume kept; the id
    of `keeper` (which one keeps it is arbitrary: the tests do not compare ids)."""
    V = sum(b.vol for b in boxes)
    M = sum(b.mass for b in boxes)
    E = sum(b.mass * b.e for b in boxes)
    cx, cy, wx, wy = moments_box(boxes)
    return Box(cx - wx / 2, cx + wx / 2, cy - wy / 2, cy + wy / 2, V, M / V,
               E / M if M > 0 else keeper.e, keeper.pid, keeper.lin)


def forms_a_box(boxes):
    """Step 1: the box of their moments has their area, to BOX_TOL."""
    A = sum(b.area for b in boxes)
    _, _, wx, wy = moments_box(boxes)
    return abs(wx * wy - A) <= BOX_TOL * A


def join_lineages(parts):
    """Step 1: the pieces of one lineage join when together, or two of them, they form a box
    again; repeated until nothing joins."""
    parts = list(parts)
    again = True
    while again:
        again = False
        for root in dict.fromkeys(p.root for p in parts):
            group = [p for p in parts if p.root == root]
            if len(group) < 2:
                continue
            if forms_a_box(group):
                rest = [p for p in parts if p.root != root]
                parts = rest + [joined(group, group[0])]
                again = True
                break
            for i in range(len(group)):
                for j in range(i + 1, len(group)):
                    if forms_a_box([group[i], group[j]]):
                        parts = [p for p in parts if p is not group[i] and p is not group[j]]
                        parts.append(joined([group[i], group[j]], group[i]))
                        again = True
                        break
                if again:
                    break
            if again:
                break
    return parts


def same_state(p, q):
    """Step 1b: density and energy equal to SAME relative (no history in the hand-made cells)."""
    def near(a, b):
        return abs(a - b) <= SAME * max(abs(a), abs(b))
    return near(p.rho, q.rho) and near(p.e, q.e)


def overlap(p, q, tx, ty):
    """Two boxes overlap by more than a snap's width both ways."""
    return (min(p.x1, q.x1) - max(p.x0, q.x0) > tx and
            min(p.y1, q.y1) - max(p.y0, q.y0) > ty)


def snapped(values, tol):
    """The distinct edges: values closer than tol (to the first of a cluster) are one, their
    mean."""
    v = sorted(values)
    out, cluster = [], [v[0]]
    for a in v[1:]:
        if a - cluster[0] > tol:
            out.append(sum(cluster) / len(cluster))
            cluster = [a]
        else:
            cluster.append(a)
    out.append(sum(cluster) / len(cluster))
    return out


def fewest_slabs(boxes, cell):
    """Step 1b: the union of non-overlapping boxes as horizontal slabs: cut into bands at every
    box's lower and upper edge, a band's covered runs along x, bands with the same runs stacked
    (edges closer than SNAP of the cell one edge). Returns the slabs as (x0, x1, y0, y1)."""
    tx, ty = SNAP * (cell.x1 - cell.x0), SNAP * (cell.y1 - cell.y0)
    xs = snapped([b.x0 for b in boxes] + [b.x1 for b in boxes], tx)
    ys = snapped([b.y0 for b in boxes] + [b.y1 for b in boxes], ty)

    def idx(v, levels):  # the snapped edge an edge is
        return min(range(len(levels)), key=lambda i: abs(levels[i] - v))

    ix = [(idx(b.x0, xs), idx(b.x1, xs)) for b in boxes]
    iy = [(idx(b.y0, ys), idx(b.y1, ys)) for b in boxes]
    bands = []
    for j in range(len(ys) - 1):
        cov = np.zeros(len(xs) - 1, bool)
        for (a, b), (c, d) in zip(ix, iy):
            if c <= j < d:
                cov[a:b] = True
        runs, i = [], 0
        while i < len(cov):
            if cov[i]:
                k = i
                while k < len(cov) and cov[k]:
                    k += 1
                runs.append((i, k))
                i = k
            else:
                i += 1
        bands.append(tuple(runs))
    slabs, j = [], 0
    while j < len(bands):
        k = j
        while k + 1 < len(bands) and bands[k + 1] == bands[j]:
            k += 1
        for a, b in bands[j]:
            slabs.append((xs[a], xs[b], ys[j], ys[k + 1]))
        j = k + 1
    return slabs


def one_states_slabs(parts, cell):
    """Step 1b: the particles of one material whose boxes do not overlap, where all of them
    hold one state, become the fewest horizontal slabs of their union, where that is fewer
    boxes: the slabs share the volume by their measure (area, times radius in r-z) and keep the
    mass and energy. A material of two or more states in the cell is left as it is."""
    tx, ty = SNAP * (cell.x1 - cell.x0), SNAP * (cell.y1 - cell.y0)
    groups = []
    for p in parts:
        for g in groups:
            if same_state(g[0], p):
                g.append(p)
                break
        else:
            groups.append([p])
    if len(groups) > 1:  # (the hand-made cells hold one material)
        return list(parts)
    out = []
    for g in groups:
        disjoint = all(not overlap(p, q, tx, ty) for i, p in enumerate(g) for q in g[i + 1:])
        slabs = fewest_slabs(g, cell) if len(g) >= 2 and disjoint else []
        if not slabs or len(slabs) >= len(g):
            out += g
            continue
        V, M = sum(p.vol for p in g), sum(p.mass for p in g)
        E = sum(p.mass * p.e for p in g)
        shapes = [Box(*s, 1.0) for s in slabs]
        total = sum(measure(s, cell.rz) for s in shapes)
        for s, keeper in zip(shapes, g):
            out.append(dataclasses.replace(s, vol=V * measure(s, cell.rz) / total, rho=M / V,
                                           e=E / M if M > 0 else keeper.e, pid=keeper.pid,
                                           lin=keeper.lin))
    return out


def smear(p, q):
    """Step 2: what merging p and q smears: the area the box of their moments has beyond
    theirs."""
    _, _, wx, wy = moments_box([p, q])
    return wx * wy - p.area - q.area


def merge_into_least_smear(parts, p):
    """Step 2: p merges with the particle (of its material) whose union with it smears least."""
    others = [q for q in parts if q is not p]
    if not others:
        return parts
    q = min(others, key=lambda q: smear(p, q))
    return [r for r in others if r is not q] + [joined([q, p], q)]


def small_and_surplus(parts, cell, vmin, nmax):
    """Step 2: a particle below vmin of its cell merges where it smears least; then while the
    material has more than nmax particles in the cell, its smallest does."""
    for p in [p for p in parts if p.vol < vmin * cell.volume()]:
        if any(q is p for q in parts):
            parts = merge_into_least_smear(parts, p)
    while len(parts) > nmax:
        parts = merge_into_least_smear(parts, min(parts, key=lambda p: p.vol))
    return parts


def fit_to_volume(p, cell):
    """Step 3: the box's area follows its volume (volume over radius in r-z: scaled about its
    centre), unless it is its volume to FULL already; its widths at most the cell's; in r-z it
    stays off the axis (y >= wy / 2)."""
    cx, cy, wx, wy = p.cx, p.cy, p.wx, p.wy
    if cell.rz and cy < 0.5 * wy:
        cy = 0.5 * wy
    target = p.vol / cy if cell.rz else p.vol
    area = wx * wy
    if abs(target - area) > FULL * area:
        f = math.sqrt(target / area)
        wx, wy = wx * f, wy * f
    wx, wy = min(wx, cell.x1 - cell.x0), min(wy, cell.y1 - cell.y0)
    if cell.rz and cy < 0.5 * wy:
        cy = 0.5 * wy
    return dataclasses.replace(p, x0=cx - wx / 2, x1=cx + wx / 2, y0=cy - wy / 2, y1=cy + wy / 2)


def merge_cell(parts, cell, vmin=1e-6, nmax=16, joins=True):
    """docs/method.md, "Merging": one cell's particles of one material, steps 1, 1b (MPM only:
    joins), 2, 3."""
    parts = join_lineages(parts)
    if joins:
        parts = one_states_slabs(parts, cell)
    parts = small_and_surplus(parts, cell, vmin, nmax)
    return [fit_to_volume(p, cell) for p in parts]
