# The face-transfer primitives of the particle sweep (docs/method.md, "Particles as boxes"; the
# paper's §4, §5): what a face takes from its donor's particles -- the parts of boxes beyond
# the face (beyond, cross_fill), the leading part of a box as a daughter (give, spawn), slabs
# from the boxes nearest the face (take_nearest) -- and the particle grid-form inflow makes
# (from_grid, conflict (b)). Inlines cimported by _psweep.pyx (no Python objects, nogil).

from libc.math cimport fabs, fmax, fmin, sqrt

from mmpc._boxes cimport box_cut, box_measure
from mmpc._parts cimport Parts

cdef extern from *:
    """
    #define MMPC_SLIVER 1e-12
    """
    # Relative round-off of volume sums: a split whose smaller part would be below SLIVER of
    # the particle is not made (the particle goes whole), and what is left of a face's flux
    # below SLIVER of it after a filling stage is round-off, not a volume to fill (it would
    # make a daughter of ~1e-17 of a cell that merging cannot reach when alone in a cell). The
    # volume mismatch, <= SLIVER of a flux, is absorbed by the cell update's normalisation
    # (mass exact).
    const double SLIVER "MMPC_SLIVER"



cdef inline double unfilled(double R, double F) noexcept nogil:
    """What is left of a face's flux F to fill: R, or 0 if it is only round-off of F."""
    return R if R > SLIVER * F else 0.0


cdef inline double _inside(double c, double lo, double hi) noexcept nogil:
    return lo if c < lo else (hi if c > hi else c)


cdef inline double _extend(bint radial, double a, double sgn, double m) noexcept nogil:
    """The end e of a box that starts at a and runs towards sgn with box_measure m."""
    cdef double q
    if not radial:
        return a + sgn * m
    q = a * a + sgn * 2.0 * m
    return sqrt(q) if q > 0.0 else 0.0


cdef struct Pieces:
    # a box [a, b] cut in two along the sweep: the piece towards the face's acceptor and the rest
    double lead0, lead1, rest0, rest1


cdef inline Pieces cut_leading(bint radial, double a, double b, double keep,
                               double sgn) noexcept nogil:
    """Box [a, b] cut where `keep` of its measure (box_measure) stays in the rest, the leading
    piece towards sgn: the one place a cut reads the face's direction. The cut is measured from
    a in both directions (box_cut); a box reflected to a positive flux and cut from its other
    end would round differently, and along the radius no coordinate is negative."""
    cdef Pieces C
    cdef double c
    if sgn > 0.0:
        c = box_cut(radial, a, b, keep)
        C.lead0 = c; C.lead1 = b; C.rest0 = a; C.rest1 = c
    else:
        c = box_cut(radial, a, b, 1.0 - keep)
        C.lead0 = a; C.lead1 = c; C.rest0 = c; C.rest1 = b
    return C


cdef inline Py_ssize_t spawn(Parts P, Py_ssize_t src, Py_ssize_t n, double vol, int cell,
                             double pos, double width, long* next_id) noexcept nogil:
    """A daughter of particle src: its state, volume vol, in cell `cell` of src's line, its
    box centred at pos with width `width` along the sweep (src's across); lineage = the
    original mother's id."""
    P.s[n] = pos
    P.ws[n] = width
    P.o[n] = P.o[src]
    P.wo[n] = P.wo[src]
    P.st[n] = P.st[src]
    P.pa[n] = cell
    P.pb[n] = P.pb[src]
    P.mat[n] = P.mat[src]
    P.vol[n] = vol
    P.rho[n] = P.rho[src]
    P.e[n] = P.e[src]
    P.pid[n] = next_id[0]
    P.seq[n] = next_id[0]
    next_id[0] += 1
    P.lin[n] = P.lin[src] if P.lin[src] >= 0 else P.pid[src]
    P.key[n] = P.fkey
    cdef Py_ssize_t v
    for v in range(P.nh):
        P.h[v * P.hs + n] = P.h[v * P.hs + src]  # a split copies the history to both parts
    return n + 1


cdef inline double beyond(Parts P, Py_ssize_t p, double edge, double sgn) noexcept nogil:
    """The volume of particle p's box beyond the face at edge (on the side sgn points to): its
    volume times the box's measure there over the whole; in the first sweep divided by the
    box's strain across (the face's flux is the volume its own motion sweeps at the height it
    had before the Lagrangian stage; docs/method.md). At most the particle's volume."""
    cdef double a = P.s[p] - 0.5 * P.ws[p], b = P.s[p] + 0.5 * P.ws[p], f, tot
    cdef double lead = b if sgn > 0.0 else a, trail = a if sgn > 0.0 else b  # towards sgn, back
    if sgn * (lead - edge) <= 0.0:
        return 0.0  # the box does not reach over the face
    if sgn * (trail - edge) >= 0.0:
        f = 1.0  # all of it is beyond
    else:
        tot = box_measure(P.radial, a, b)
        f = box_measure(P.radial, fmin(edge, lead), fmax(edge, lead)) / tot if tot > 0.0 else 1.0
    if P.first and P.st[p] > 0.0:
        f = f / P.st[p]
    if f > 1.0:
        f = 1.0
    return f * P.vol[p]


cdef inline Py_ssize_t give(Parts P, Py_ssize_t p, double v, int A, double lo, double hi,
                            double sgn, Py_ssize_t n, long* next_id) noexcept nogil:
    """Volume v of particle p over the face into cell A ([lo, hi] along the sweep): the
    leading part of its box (towards sgn) with that share of its volume becomes a daughter in
    A (the two pieces keep the box's first moment; the daughter's centre is kept inside A);
    if v is all of p (to round-off), p goes over whole, where it is. Returns the count."""
    cdef Pieces C
    if v >= P.vol[p] * (1.0 - SLIVER):
        P.pa[p] = A
        return n
    C = cut_leading(P.radial, P.s[p] - 0.5 * P.ws[p], P.s[p] + 0.5 * P.ws[p],
                    (P.vol[p] - v) / P.vol[p], sgn)
    n = spawn(P, p, n, v, A, _inside(0.5 * (C.lead0 + C.lead1), lo, hi), C.lead1 - C.lead0,
              next_id)
    P.s[p] = 0.5 * (C.rest0 + C.rest1)
    P.ws[p] = C.rest1 - C.rest0
    P.vol[p] -= v
    return n


cdef inline double take_nearest(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1,
                                int D, int A, int mats, double edge, double dlo, double dhi,
                                double alo, double ahi, double need, double sgn,
                                Py_ssize_t* n, long* next_id, double* pmf,
                                double* eflux) noexcept nogil:
    """Fill `need` volume from D's particles of the materials whose bits are set in mats,
    the box whose leading end is nearest the face first: a slab of its leading side with the
    volume still needed goes against the face into A ([alo, ahi]), and what is left of the
    box steps back by as much as keeps the pair's first moment (inside D, [dlo, dhi]); a
    particle smaller than what is left goes over whole, where it is. Returns the volume still
    missing."""
    cdef Py_ssize_t q, best
    cdef double d, dbest, v, e2, old, new
    cdef Pieces C
    while need > 0.0:
        best = -1
        dbest = 1e300
        for q in range(b0, b1):
            if P.pa[order[q]] != D or P.vol[order[q]] <= 0.0:
                continue
            if not (mats >> P.mat[order[q]]) & 1:
                continue
            d = fabs(P.s[order[q]] + sgn * 0.5 * P.ws[order[q]] - edge)
            if d < dbest:
                dbest = d
                best = order[q]
        if best < 0:
            break
        if P.vol[best] <= need * (1.0 + SLIVER):
            v = P.vol[best]
            P.pa[best] = A
        else:
            v = need
            C = cut_leading(P.radial, P.s[best] - 0.5 * P.ws[best],
                            P.s[best] + 0.5 * P.ws[best], (P.vol[best] - v) / P.vol[best], sgn)
            # the leading piece's measure, as a slab against the face: [edge, e2] towards sgn
            e2 = _extend(P.radial, edge, sgn, box_measure(P.radial, C.lead0, C.lead1))
            old = 0.5 * (C.lead0 + C.lead1)
            new = 0.5 * (edge + e2)
            n[0] = spawn(P, best, n[0], v, A, _inside(new, alo, ahi),
                         e2 - edge if sgn > 0.0 else edge - e2, next_id)
            P.s[best] = 0.5 * (C.rest0 + C.rest1)
            P.ws[best] = C.rest1 - C.rest0
            P.vol[best] -= v
            P.s[best] = _inside(P.s[best] - v * (new - old) / P.vol[best], dlo, dhi)
        pmf[P.mat[best]] += sgn * P.rho[best] * v
        eflux[0] += sgn * P.rho[best] * v * P.e[best]
        need -= v
    return need if need > 0.0 else 0.0


cdef inline double cross_fill(Parts P, int[::1] order, Py_ssize_t b0, Py_ssize_t b1, int D,
                              int A, int* onp, double edge, double alo, double ahi,
                              double need, double sgn, bint split, bint grow, Py_ssize_t* n,
                              long* next_id, double* pmf, double* eflux) noexcept nogil:
    """D's particles (of the materials onp marks) whose boxes reach beyond the face fill
    `need` with the parts beyond (beyond()). split (MPM): if those carry more, every one gives
    the same share of its part (pro rata); if less and `grow` (D holds no grid material to
    fill the rest), every one gives as much more, up to all of itself; each gives the leading
    part of its box (give()). Not split (PIC): the particles whose centre is beyond the face go
    over whole. Returns the volume still missing (never below 0)."""
    cdef Py_ssize_t q, p
    cdef double S = 0.0, ratio = 1.0, v, given = 0.0
    if need <= 0.0:
        return need
    if not split:
        for q in range(b0, b1):
            p = order[q]
            if P.pa[p] == D and P.vol[p] > 0.0 and onp[P.mat[p]] and \
                    sgn * (P.s[p] - edge) > 0.0:  # its centre beyond the face
                v = P.vol[p]
                P.pa[p] = A
                given += v
                pmf[P.mat[p]] += sgn * P.rho[p] * v
                eflux[0] += sgn * P.rho[p] * v * P.e[p]
        return need - given if given < need else 0.0
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] == D and P.vol[p] > 0.0 and onp[P.mat[p]]:
            S += beyond(P, p, edge, sgn)
    if S <= 0.0:
        return need
    if split and (S > need * (1.0 + SLIVER) or (grow and S < need)):
        ratio = need / S
    for q in range(b0, b1):
        p = order[q]
        if P.pa[p] != D or P.vol[p] <= 0.0 or not onp[P.mat[p]]:
            continue
        v = beyond(P, p, edge, sgn)
        if v <= 0.0:
            continue
        v = v * ratio
        if v > P.vol[p] * (1.0 - SLIVER):
            v = P.vol[p]
        n[0] = give(P, p, v, A, alo, ahi, sgn, n[0], next_id)
        given += v
        pmf[P.mat[p]] += sgn * P.rho[p] * v
        eflux[0] += sgn * P.rho[p] * v * P.e[p]
    if given >= need:
        return 0.0
    return need - given




cdef inline Py_ssize_t from_grid(Parts P, Py_ssize_t n, int A, int line, int m, double edge,
                                 double sgn, double alo, double ahi, double fv, double fm,
                                 double fe, double ocent, double owid, double odiv,
                                 double[:, :, :, :] hg, int D, long* next_id) noexcept nogil:
    """Conflict (b) (§6): grid-form material m entering cell A of line `line` (over the face at
    edge, towards sgn) where it is on particles becomes a particle there, with the flux's
    volume fv, mass fm and energy fe and the history of the donor D's grid copy hg: a box
    against the face inside A ([alo, ahi]), the cell's width across (ocent, owid; odiv: what
    turns a box's area times owid into volume). Returns the count."""
    cdef double e2 = _extend(P.radial, edge, sgn, fabs(fv) / (owid * odiv))
    cdef Py_ssize_t v
    P.s[n] = _inside(0.5 * (edge + e2), alo, ahi)
    P.ws[n] = fabs(e2 - edge)
    P.o[n] = ocent
    P.wo[n] = owid
    P.st[n] = 1.0
    P.pa[n] = A
    P.pb[n] = line
    P.mat[n] = m
    P.vol[n] = fabs(fv)
    P.rho[n] = fm / fv
    P.e[n] = fe / fm
    P.pid[n] = next_id[0]
    P.seq[n] = next_id[0]
    next_id[0] += 1
    P.lin[n] = -1
    P.key[n] = P.fkey
    for v in range(P.nh):
        P.h[v * P.hs + n] = hg[v, m, line, D]
    return n + 1
