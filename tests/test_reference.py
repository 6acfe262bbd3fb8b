"""The particle kernels against the NumPy reference of docs/method.md's rules (tests/reference.py)
on hand-made cells: one face's transfer (the sweep, run as a step of the line of three cells of
tests/test_particles.py, merging off) and one cell's merge (_pmerge.merge).

Tolerances. Every number here is O(1) and comes out of a few to a few tens of floating-point
operations (a cut, a shift, a moments box's sqrt of a variance), so kernel and reference agree
to ~1e-15; the two compute in different orders, and the sweep's cell update scales each volume
by its cell's ratio (1 to round-off). TOL = 1e-12 is a thousand times that round-off and far
below the smallest error of a rule (a wrong share, cut or slab moves an edge or a volume by
>= 1e-3 in these cells). The cases stay far from the method's own tolerances but one: a box
1e-10 off its volume, which step 3 leaves (1e-9) and a rescale would move by 5e-12 > TOL."""
import numpy as np
import pytest

from helpers import line, merge_kernel, no_merge
from mmpc.state import G
from reference import (Box, Cell, face_transfer, from_centre, merge_cell, table)

TOL = 1e-12
LIGHT, HEAVY = 0, 1  # the line's materials: light on the grid, heavy on particles


# ---- the face transfer --------------------------------------------------------------------

def kernel_line(cells, dt, y=(0.0, 1.0), geometry="planar"):
    """The line of three unit cells [0, 1], [1, 2], [2, 3] (tests/helpers.py, line: light
    inflow on the left, u = 1, no pressure) holding cells[i] (Boxes of heavy) in cell i and
    light in the rest of each cell, one step of dt without merging. Returns the boxes per cell
    after the step and the cells' heavy volume and mass (the grid state)."""
    h = line(heavy=(1.0, 2.0), n=3, y=y, geometry=geometry)
    no_merge(h)
    P, s = h.part, h.state
    P.n = 0
    for i, boxes in enumerate(cells):
        for b in boxes:
            P.add(x=[b.cx], y=[b.cy], wx=[b.wx], wy=[b.wy], pk=G, pi=G + i, mat=HEAVY,
                  vol=[b.vol], rho=[b.rho], e=[0.0])
        V = sum(b.vol for b in boxes)
        M = sum(b.mass for b in boxes)
        cv = s.geom.vol[G, G + i]
        s.vf[HEAVY, G, G + i] = V / cv
        s.vf[LIGHT, G, G + i] = 1.0 - V / cv
        s.rho_m[HEAVY, G, G + i] = M / V if V > 0 else 0.0
        s.rho_m[LIGHT, G, G + i] = 1.0
        s.rho[G, G + i] = (M + (cv - V)) / cv
    h.step(dt)
    n = P.n
    out = []
    for i in range(3):
        k = np.flatnonzero((P.pi[:n] == G + i) & (P.vol[:n] > 0))
        out.append([Box(P.x[j] - P.wx[j] / 2, P.x[j] + P.wx[j] / 2, P.y[j] - P.wy[j] / 2,
                        P.y[j] + P.wy[j] / 2, P.vol[j], P.rho[j]) for j in k])
    cv = s.geom.vol[G, G:G + 3]
    V = s.vf[HEAVY, G, G:G + 3] * cv
    M = V * s.rho_m[HEAVY, G, G:G + 3]
    return out, V, M


def reference_line(cells, dt, cell_volume=1.0):
    """The same step by the reference: the boxes move by dt (u = 1); the face x = 1 takes light
    only (cell 0 holds no particles); the face x = 2 is the transfer out of cell 1 into cell 2;
    the face x = 3 takes cell 2's light (the cases keep cell 2's boxes off it). Returns the
    boxes per cell after the step and the face x = 2's Transfer."""
    assert not cells[0]
    moved = [[b.moved(dt) for b in c] for c in cells]
    light = [cell_volume - sum(b.vol for b in c) for c in moved]
    F = dt * cell_volume  # u = 1 over a unit length: the flux is dt of the cell
    t = face_transfer(moved[1], F, 2.0, (1.0, 2.0), (2.0, 3.0), light[1])
    out = face_transfer(moved[2], F, 3.0, (2.0, 3.0), (3.0, 4.0), light[2])
    assert not out.made and out.grid == pytest.approx(F)  # cell 2 gives only light
    assert t.volume == pytest.approx(F, abs=TOL)  # the reference's face takes its flux
    return [[], t.left, moved[2] + t.made], t


def compare_line(cells, dt, y=(0.0, 1.0), geometry="planar"):
    """The kernel's step against the reference's: the boxes left in the donor and made in the
    acceptor (sorted (x0, x1, y0, y1, vol, rho, e)), and the heavy volume, mass and first
    moment that crossed the face x = 2 (what cell 2 holds beyond what it held: its own boxes
    stay)."""
    cv = (y[1] - y[0]) * (0.5 * (y[0] + y[1]) if geometry == "axisymmetric" else 1.0)
    got, V, M = kernel_line(cells, dt, y, geometry)
    want, t = reference_line(cells, dt, cv)
    for i in (1, 2):
        a, b = table(got[i]), table(want[i])
        assert a.shape == b.shape, (i, a, b)
        assert np.abs(a - b).max(initial=0.0) <= TOL, (i, a, b)
    own = [b.moved(dt) for b in cells[2]]
    crossed_V = V[2] - sum(b.vol for b in own)
    crossed_M = M[2] - sum(b.mass for b in own)
    crossed_X = sum(b.vol * b.cx for b in got[2]) - sum(b.vol * b.cx for b in own)
    assert crossed_V == pytest.approx(sum(b.vol for b in t.made), abs=TOL)
    assert crossed_M == pytest.approx(t.particle_mass, abs=TOL)
    assert crossed_X == pytest.approx(t.particle_moment, abs=TOL)
    # the face's flux, all of it: heavy and light
    assert crossed_V + t.grid == pytest.approx(dt * cv, abs=TOL)
    return t


def test_wholly_and_partly_beyond_give_their_parts_and_the_grid_fills_the_rest():
    # after the move (dt 0.3) a [2.05, 2.25] is wholly beyond x = 2 (0.2), b [1.5, 2.1] beyond
    # by 0.1 of its 0.6 (0.05): 0.25 of the face's 0.3; the light (0.5 in cell 1) the rest
    cells = [[], [Box(1.75, 1.95, 0.0, 0.5, 0.2, rho=10.0),
                  Box(1.2, 1.8, 0.0, 1.0, 0.3, rho=12.0)], []]
    t = compare_line(cells, 0.3)
    assert t.grid == pytest.approx(0.05)


def test_parts_offering_more_than_the_flux_give_pro_rata():
    # a cell full of heavy on boxes whose volumes exceed their areas: after dt 0.3, a
    # [1.5, 2.2] x [0, .5] offers 0.5 * 0.2 / 0.7, b [1.8, 2.2] x [.5, 1] 0.5 * 0.2 / 0.4;
    # together 0.39 > 0.3: each gives 0.3 / 0.39 of its part
    cells = [[], [Box(1.2, 1.9, 0.0, 0.5, 0.5, rho=10.0),
                  Box(1.5, 1.9, 0.5, 1.0, 0.5, rho=14.0)], []]
    t = compare_line(cells, 0.3)
    assert t.grid == 0.0 and len(t.made) == 2


def test_a_donor_without_grid_material_gives_as_much_more():
    # full of heavy, boxes wider than their volumes: after dt 0.3 the two [1.8, 2.3] offer
    # 0.2 * 0.3 / 0.5 each, 0.24 < 0.3, and nothing else can fill: each gives 1.25x its part
    cells = [[], [Box(1.0, 1.5, 0.0, 1.0, 0.6, rho=10.0),
                  Box(1.5, 2.0, 0.0, 0.5, 0.2, rho=11.0),
                  Box(1.5, 2.0, 0.5, 1.0, 0.2, rho=13.0)], []]
    t = compare_line(cells, 0.3)
    assert len(t.made) == 2 and sum(b.vol for b in t.made) == pytest.approx(0.3)


def test_a_daughter_reaching_back_into_the_donor_is_centred_inside_the_acceptor():
    # full of heavy: after dt 0.1 a [1.1, 2.1] offers 0.02 of its 0.2, b [1.1, 2.0] nothing;
    # grown fivefold a gives half of itself, [1.6, 2.1], whose centre (1.85) is in the donor:
    # the daughter is centred at the face, [1.75, 2.25] (the pair's Σ V x then moves)
    cells = [[], [Box(1.0, 2.0, 0.0, 0.5, 0.2, rho=10.0),
                  Box(1.0, 1.9, 0.5, 1.0, 0.8, rho=12.0)], []]
    t = compare_line(cells, 0.1)
    assert [b.cx for b in t.made] == [pytest.approx(2.0)]


def test_growing_parts_that_run_out_then_a_slab_from_the_nearest():
    # full of heavy: after dt 0.3 two thin boxes are wholly beyond (0.05 each), b [1.3, 2.1]
    # offers 0.9 * 0.1 / 0.8; grown by 0.3 / 0.2125 the thin ones give all of themselves, b its
    # grown part, 0.041 is still missing: a slab of it from the box nearest the face (b's rest)
    cells = [[], [Box(1.8, 1.9, 0.0, 0.5, 0.05, rho=10.0),
                  Box(1.0, 1.8, 0.0, 1.0, 0.9, rho=12.0),
                  Box(1.9, 2.0, 0.5, 1.0, 0.05, rho=15.0)], []]
    t = compare_line(cells, 0.3)
    assert len(t.made) == 4


def test_what_the_grid_material_cannot_fill_comes_as_a_slab_from_the_nearest_box():
    # after dt 0.3 no box reaches x = 2; light has 0.1 of the 0.3: slabs of the 0.2 left, from
    # the box whose leading end is nearest the face first (a [1.3, 1.8] ends nearer than b)
    cells = [[], [Box(1.0, 1.5, 0.0, 0.5, 0.5, rho=10.0),
                  Box(1.0, 1.4, 0.5, 1.0, 0.4, rho=16.0)], []]
    t = compare_line(cells, 0.3)
    assert t.grid == pytest.approx(0.1) and len(t.made) == 1


def test_boxes_reaching_back_over_a_face_from_its_acceptor_stay():
    # cell 1's box reaches back over x = 1 (into the face's donor, cell 0), cell 2's back over
    # x = 2 (into cell 1): neither face takes or moves them; light fills both faces
    cells = [[], [Box(0.7, 1.5, 0.0, 1.0, 0.6, rho=10.0)],
             [Box(1.7, 2.3, 0.0, 0.5, 0.3, rho=12.0)]]
    t = compare_line(cells, 0.2)
    assert not t.made and t.grid == pytest.approx(0.2)


def test_rz_along_the_axis_shares_by_length():
    # r-z, the row at radii [1, 2] (cell volume 1.5): along z the measure is the length, so
    # the pro-rata case holds with volumes area x radius
    cells = [[], [Box(1.2, 1.9, 1.0, 1.5, 0.6, rho=10.0),
                  Box(1.5, 1.9, 1.5, 2.0, 0.9, rho=14.0)], []]
    t = compare_line(cells, 0.3, y=(1.0, 2.0), geometry="axisymmetric")
    assert t.grid == 0.0 and len(t.made) == 2


# ---- the merge ----------------------------------------------------------------------------

def run_merge(boxes, cell=Cell(0.0, 1.0, 0.0, 1.0), **kw):
    """The kernel and the reference on one cell's particles (Boxes with their pid, lin, rho,
    e). Returns both particle sets as Boxes."""
    got = merge_kernel([b.cx for b in boxes], [b.cy for b in boxes], [b.wx for b in boxes],
                       [b.wy for b in boxes], [b.vol for b in boxes], [b.lin for b in boxes],
                       pid=[b.pid for b in boxes], e=[b.e for b in boxes],
                       rho=[b.rho for b in boxes], cell=(cell.x0, cell.x1, cell.y0, cell.y1),
                       rz=cell.rz, **kw)
    got = [from_centre(x, y, wx, wy, v, rho=r, e=e)
           for x, y, wx, wy, v, r, e in zip(got["x"], got["y"], got["wx"], got["wy"],
                                            got["vol"], got["rho"], got["e"])]
    return got, merge_cell(boxes, cell, **kw)


def compare_merge(boxes, cell=Cell(0.0, 1.0, 0.0, 1.0), moment=True, **kw):
    """The merged boxes (sorted (x0, x1, y0, y1, vol, rho, e): the union's shape, the count and
    each one's state), the totals of volume, mass and energy, and Σ V x, Σ V y where the method
    keeps them: a merge is the box of the moments, step 3 scales about the centre, and planar
    slabs of pieces whose volumes are their areas hold the same volume where it was. Not kept
    (moment=False): in r-z the slabs' share by area x radius and the push off the axis."""
    got, want = run_merge(boxes, cell, **kw)
    a, b = table(got), table(want)
    assert a.shape == b.shape, (a, b)
    assert np.abs(a - b).max() <= TOL, (a, b)

    def sums(ps):
        return np.array([sum(p.vol for p in ps), sum(p.mass for p in ps),
                         sum(p.mass * p.e for p in ps), sum(p.vol * p.cx for p in ps),
                         sum(p.vol * p.cy for p in ps)])

    before, after = sums(boxes), sums(got)
    assert np.abs(after[:3] - before[:3]).max() <= TOL  # V, M, E kept
    if moment:
        assert np.abs(after[3:] - before[3:]).max() <= TOL  # Σ V x, Σ V y kept
    return got, want


def piece(x0, x1, y0, y1, pid, lin=-1, rho=2.0, e=0.0, vol=None):
    vol = (x1 - x0) * (y1 - y0) if vol is None else vol
    return Box(x0, x1, y0, y1, vol, rho=rho, e=e, pid=pid, lin=lin)


def test_a_lineage_whose_pieces_form_a_box_joins_whole():
    # a mother and two daughters side by side fill [0, 1] x [0, .5]: one box; a particle of
    # another lineage and state beside them stays
    boxes = [piece(0.0, 0.3, 0.0, 0.5, 0, e=1.0), piece(0.3, 0.7, 0.0, 0.5, 1, lin=0, rho=3.0),
             piece(0.7, 1.0, 0.0, 0.5, 2, lin=0, rho=4.0, e=2.0),
             piece(0.2, 0.6, 0.6, 0.9, 3, e=5.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 2


def test_a_pinwheel_of_one_lineage_joins_though_no_two_of_it_form_a_box():
    # five pieces of one lineage tile the cell as a pinwheel (four around a centre square):
    # together they are a box, no two of them are; each its own state (nothing for step 1b)
    boxes = [piece(0.0, 0.7, 0.0, 0.3, 0, e=1.0), piece(0.7, 1.0, 0.0, 0.7, 1, lin=0, e=2.0),
             piece(0.3, 1.0, 0.7, 1.0, 2, lin=0, e=3.0), piece(0.0, 0.3, 0.3, 1.0, 3, lin=0, e=4.0),
             piece(0.3, 0.7, 0.3, 0.7, 4, lin=0, e=5.0, rho=3.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 1


def test_two_pieces_of_a_lineage_join_when_only_they_form_a_box():
    # the three pieces are no box (a gap before the third), the first two are: they join, the
    # third stays (each its own state, so step 1b has nothing to join)
    boxes = [piece(0.0, 0.4, 0.0, 1.0, 0), piece(0.4, 0.7, 0.0, 1.0, 1, lin=0, e=1.0),
             piece(0.8, 1.0, 0.0, 0.5, 2, lin=0, e=2.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 2
    # pieces of two lineages that form a box do not join in step 1 (other states: not in 1b)
    got, _ = compare_merge([piece(0.0, 0.5, 0.0, 1.0, 0), piece(0.5, 1.0, 0.0, 1.0, 1, e=1.0)])
    assert len(got) == 2


def test_one_states_boxes_become_the_fewest_slabs():
    # four boxes of four lineages, one state: [0, 1] x [0, .5] in three pieces and [0, .3] x
    # [.5, 1] -> two slabs, the volume shared by area
    boxes = [piece(0.0, 0.5, 0.0, 0.25, 0), piece(0.5, 1.0, 0.0, 0.25, 1),
             piece(0.0, 1.0, 0.25, 0.5, 2), piece(0.0, 0.3, 0.5, 1.0, 3)]
    got, _ = compare_merge(boxes)  # volumes = areas: the slabs keep Σ V x
    assert len(got) == 2


def test_slabs_keep_a_gap_between_runs_and_stack_equal_bands():
    # two columns with a gap between them, each in two pieces: two slabs, one per column
    boxes = [piece(0.0, 0.3, 0.0, 0.5, 0), piece(0.6, 1.0, 0.0, 0.5, 1),
             piece(0.0, 0.3, 0.5, 1.0, 2), piece(0.6, 1.0, 0.5, 1.0, 3)]
    got, _ = compare_merge(boxes)
    assert len(got) == 2


def test_slabs_in_rz_share_the_volume_by_area_times_radius():
    # the L of test_particles in the cell [0, 1] x [1, 2] of r-z: volumes area x radius
    cell = Cell(0.0, 1.0, 1.0, 2.0, rz=True)
    boxes = [piece(0.0, 0.5, 1.0, 1.5, 0, vol=0.25 * 1.25),
             piece(0.5, 1.0, 1.0, 1.5, 1, vol=0.25 * 1.25),
             piece(0.0, 0.5, 1.5, 2.0, 2, vol=0.25 * 1.75)]
    got, _ = compare_merge(boxes, cell, moment=False)
    assert len(got) == 2


def test_overlapping_boxes_of_one_state_stay():
    boxes = [piece(0.0, 0.5, 0.0, 1.0, 0), piece(0.4, 0.9, 0.0, 1.0, 1)]
    got, _ = compare_merge(boxes)
    assert len(got) == 2


def test_a_material_of_two_states_in_a_cell_keeps_its_boxes():
    # two boxes of state e = 3 form [0, 1] x [0, .5]; a third of state e = 4 lies above: the
    # material holds two states here (a wave is crossing the cell), so step 1b leaves all
    # three (docs/method.md; decisions.md: joining each state apart measured no fewer
    # particles); one state more and the two would be one slab (the test above)
    boxes = [piece(0.0, 0.5, 0.0, 0.5, 0, e=3.0), piece(0.5, 1.0, 0.0, 0.5, 1, e=3.0),
             piece(0.0, 0.5, 0.5, 1.0, 2, e=4.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 3


def test_a_small_particle_merges_where_it_smears_least():
    # 1e-7 of the cell beside b (in line) and far from c: it joins b, as the box of their
    # moments, then fitted to its volume (step 3)
    boxes = [piece(0.0, 0.2, 0.4, 0.6, 0, vol=1e-7), piece(0.2, 0.4, 0.4, 0.6, 1, e=1.0),
             piece(0.8, 1.0, 0.8, 1.0, 2, e=2.0, rho=3.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 2


def test_the_cap_merges_the_smallest_until_nmax_are_left():
    boxes = [piece(0.0, 0.2, 0.4, 0.6, 0, vol=0.01, e=0.0),
             piece(0.2, 0.4, 0.4, 0.6, 1, vol=0.02, e=1.0),
             piece(0.4, 0.6, 0.0, 0.2, 2, vol=0.035, e=2.0, rho=5.0),
             piece(0.7, 0.9, 0.7, 0.9, 3, vol=0.04, e=3.0)]
    got, _ = compare_merge(boxes, nmax=2)
    assert len(got) == 2


def test_boxes_fit_their_volumes_inside_the_cell():
    # a box whose area is not its volume is scaled about its centre; one wider than the cell
    # after that is held to the cell's width; one whose area is its volume to 1e-10 is left
    boxes = [piece(0.1, 0.3, 0.1, 0.3, 0, vol=0.09), piece(0.0, 0.9, 0.5, 0.7, 1, vol=0.5, e=1.0),
             piece(0.6, 0.8, 0.1, 0.3, 2, vol=0.04 * (1 + 1e-10), e=2.0)]
    got, _ = compare_merge(boxes)
    assert len(got) == 3


def test_rz_boxes_stay_off_the_axis():
    # r-z cell [0, 1] x [0, 1] on the axis: a box reaching below r = 0 is pushed up to
    # y = wy / 2 (Σ V y not kept), then its area follows volume / radius
    cell = Cell(0.0, 1.0, 0.0, 1.0, rz=True)
    boxes = [piece(0.2, 0.6, -0.1, 0.3, 0, vol=0.02), piece(0.6, 0.9, 0.5, 0.9, 1, vol=0.084,
                                                            e=1.0)]
    got, _ = compare_merge(boxes, cell, moment=False)
    assert len(got) == 2
