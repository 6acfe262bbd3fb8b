# The particle sweep's view of the particle record (mmpc/particles.py RECORD declares its
# fields; tests/test_record.py checks every place here against it): the record's arrays as raw
# pointers, with the roles of x/y, wx/wy, sx/sy and pi/pk taken along or across the sweep, and
# the operations on whole particles (a block moved down, the new particles reordered). Inlines
# cimported by _transfer.pxd and _psweep.pyx (no Python objects, nogil).

from mmpc._particles cimport ParticleArrays, ParticleWork


cdef struct Parts:
    double* s      # centre coordinate along the sweep
    double* o      # the other coordinate
    double* ws     # box width along the sweep
    double* wo     # box width across
    double* st     # the box's strain across in the Lagrangian stage (first sweep)
    int* pa        # cell index along the sweep
    int* pb        # line index
    int* mat
    double* vol
    double* rho
    double* e
    long* pid
    long* lin
    long* seq
    double* h      # history variables: h[v * hs + p]
    Py_ssize_t nh
    Py_ssize_t hs
    int* key       # per new particle: the face that made it (for the order, see particle_sweep)
    int fkey       # the face being filled
    bint radial    # the sweep runs along the radius of an r-z grid (box_measure)
    bint first     # the first sweep of the step


cdef inline Parts parts_view(ParticleArrays A, int axis, bint radial, bint first,
                             int* keys) noexcept:
    """The sweep's view of the particles: along the sweep x (axis 0) or y (axis 1)."""
    cdef Parts P
    if axis == 0:
        P.s = &A.x[0]; P.o = &A.y[0]; P.ws = &A.wx[0]; P.wo = &A.wy[0]; P.st = &A.sy[0]
        P.pa = &A.pi[0]; P.pb = &A.pk[0]
    else:
        P.s = &A.y[0]; P.o = &A.x[0]; P.ws = &A.wy[0]; P.wo = &A.wx[0]; P.st = &A.sx[0]
        P.pa = &A.pk[0]; P.pb = &A.pi[0]
    P.mat = &A.mat[0]
    P.vol = &A.vol[0]; P.rho = &A.rho[0]; P.e = &A.e[0]; P.pid = &A.pid[0]; P.lin = &A.lin[0]
    P.seq = &A.seq[0]
    P.nh = A.nh
    P.hs = A.h.shape[1]
    P.h = &A.h[0, 0] if A.nh > 0 else NULL
    P.key = keys
    P.radial = radial
    P.first = first
    return P


ctypedef fused field_t:
    int
    long
    double


cdef inline void _permute(field_t* a, Py_ssize_t cnt, int* dest, field_t* t) noexcept nogil:
    """a[dest[q]] = a[q] for q < cnt, through the work t (cnt values)."""
    cdef Py_ssize_t q
    for q in range(cnt):
        t[dest[q]] = a[q]
    for q in range(cnt):
        a[q] = t[q]


cdef inline void move_block(Parts P, Py_ssize_t src, Py_ssize_t dst,
                            Py_ssize_t cnt) noexcept nogil:
    """Particles [src, src + cnt) to [dst, dst + cnt), dst <= src (all fields, history, keys)."""
    cdef Py_ssize_t q, v
    if dst == src:
        return
    for q in range(cnt):
        P.s[dst + q] = P.s[src + q]
        P.o[dst + q] = P.o[src + q]
        P.ws[dst + q] = P.ws[src + q]
        P.wo[dst + q] = P.wo[src + q]
        P.st[dst + q] = P.st[src + q]
        P.pa[dst + q] = P.pa[src + q]
        P.pb[dst + q] = P.pb[src + q]
        P.mat[dst + q] = P.mat[src + q]
        P.vol[dst + q] = P.vol[src + q]
        P.rho[dst + q] = P.rho[src + q]
        P.e[dst + q] = P.e[src + q]
        P.pid[dst + q] = P.pid[src + q]
        P.lin[dst + q] = P.lin[src + q]
        P.seq[dst + q] = P.seq[src + q]
        P.key[dst + q] = P.key[src + q]
        for v in range(P.nh):
            P.h[v * P.hs + dst + q] = P.h[v * P.hs + src + q]


cdef inline void reorder_new(Parts P, Py_ssize_t n, Py_ssize_t nn, long next_id,
                             Py_ssize_t nkeys, ParticleWork W) noexcept nogil:
    """Put the particles [n, nn) a sweep made in the order of their faces' keys (stable: in
    the order each face made them) and number them from next_id in that order: the order and
    ids a line-by-line walk gives. W.fstart (nkeys + 1), dest, tmp: work."""
    cdef Py_ssize_t k, p, q, cnt = nn - n, v
    cdef int[::1] start = W.fstart
    cdef int* dest = &W.dest[0]
    cdef void* tmp = &W.tmp[0]  # room for one field of any of the types
    for k in range(nkeys + 1):
        start[k] = 0
    for p in range(n, nn):
        start[P.key[p] + 1] += 1
    for k in range(nkeys):
        start[k + 1] += start[k]
    for p in range(n, nn):
        dest[p - n] = start[P.key[p]]
        start[P.key[p]] += 1
    _permute(P.s + n, cnt, dest, <double*> tmp)
    _permute(P.o + n, cnt, dest, <double*> tmp)
    _permute(P.ws + n, cnt, dest, <double*> tmp)
    _permute(P.wo + n, cnt, dest, <double*> tmp)
    _permute(P.st + n, cnt, dest, <double*> tmp)
    _permute(P.vol + n, cnt, dest, <double*> tmp)
    _permute(P.rho + n, cnt, dest, <double*> tmp)
    _permute(P.e + n, cnt, dest, <double*> tmp)
    for v in range(P.nh):
        _permute(P.h + v * P.hs + n, cnt, dest, <double*> tmp)
    _permute(P.pa + n, cnt, dest, <int*> tmp)
    _permute(P.pb + n, cnt, dest, <int*> tmp)
    _permute(P.mat + n, cnt, dest, <int*> tmp)
    _permute(P.lin + n, cnt, dest, <long*> tmp)
    for q in range(cnt):
        P.pid[n + q] = next_id + q
        P.seq[n + q] = next_id + q
