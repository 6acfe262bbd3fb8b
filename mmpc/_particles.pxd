# The particle kernels' shared types (defined in _particles.pyx; _psweep, _pmerge and _plagrange
# cimport them): the particle store's arrays as the kernels take them (the record: mmpc/particles.py
# RECORD), the sweep's grid-side arrays of one direction, and the kernels' scratch, allocated once
# and grown with the store's capacity.

cpdef enum Method:
    # the particle method (Particles.method), switched on in particle_sweep
    MPM = 0
    PIC = 1


from mmpc._multi cimport Materials, SweepFaces


cdef inline double no_value() noexcept nogil:
    """A max-combined history variable's "no value yet", below any value one takes
    (_particles.NO_VALUE)."""
    return -1e300


cdef class ParticleArrays:
    # mmpc.particles.ParticleStore's arrays (capacity cap; particles 0..n-1 live in them)
    cdef readonly Py_ssize_t cap, nh
    cdef double[::1] x, y, wx, wy, sx, sy, vol, rho, e
    cdef int[::1] pk, pi, mat
    cdef long[::1] pid, lin, seq
    cdef double[:, ::1] h           # history (nh, cap)


cdef class SweepGrid:
    # the grid-side arrays of one sweep direction, indexed [line, cell along] (the y sweep's are
    # the transposed views); see SweepGrid's docstring for each array's role
    cdef readonly int axis          # 0: the x sweep (lines are rows), 1: the y sweep
    cdef readonly dict arrays       # the arrays by name, as given (tests/test_walk.py)
    cdef readonly bint radial
    cdef readonly int ng
    cdef readonly int void_m         # PIC's void, the hole whole particles leave (-1: none)
    # the cell state
    cdef double[:, :, :] vf, rho_m, e_m
    cdef double[:, :] rho, e
    # the step's face volume fluxes and the cell volume
    cdef double[:, :] own, other, vol
    # out: the face fluxes
    cdef double[:, :] mf, ef
    cdef double[:, :, :] fv, fm, fe, pfm
    # geometry
    cdef double[::1] edges, ocent, owid, odiv
    # the particles' cell arrays
    cdef int[::1] is_pmat
    cdef int[:, :] has_p, pband
    cdef double[:, :, :] pV, pM, pE, ratio
    cdef int[:, :, :] gone
    # the history's grid copy
    cdef double[:, :, :, :] hg, hf, hp
    cdef int[::1] hmax
    # the same cell and face arrays as the grid sweep takes them (_multi.advect_mm's lines, for
    # the lines without particle material: _psweep.grid_lines)
    cdef readonly Materials mats
    cdef readonly SweepFaces faces


cdef class ParticleWork:
    # scratch of the particle kernels; see ParticleWork's docstring
    cdef readonly Py_ssize_t threads, cap
    cdef int[::1] start, cursor, order, keys, dest, fstart
    cdef readonly int[::1] glines  # (read by tests/test_walk.py)
    cdef long[::1] roots
    cdef int[::1] gnext, gfirst
    cdef double[::1] tmp, upx, upy
    cdef double[:, ::1] avail, room, pmf, M, Px, Py
    cdef int[:, ::1] cls, onp
    cdef Py_ssize_t[::1] base, end, cuts
    cdef double[:, :, ::1] prev
    cdef int reserve(self, Py_ssize_t cap) except -1


cdef void bucket_cells(int* pb, int* pa, Py_ssize_t n, Py_ssize_t NC, int[::1] start,
                       int[::1] order, int[::1] cursor) noexcept nogil
