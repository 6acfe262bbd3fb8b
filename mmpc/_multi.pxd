# The multi-material sweep's types and its line kernel, for the particle sweep (_psweep.pyx),
# which hands it the lines that hold no particle material (docs/decisions.md, "Lines without
# particle material go by the grid sweep").

cdef class Materials:
    cdef readonly dict arrays
    cdef double[:, :, :] vf, rho_m, e_m
    cdef double[:, :] rho, e


cdef class SweepFaces:
    cdef readonly dict arrays
    cdef double[:, :] own, other, mf, ef
    cdef double[:, :, :] fv, fm, fe


cdef void _mm_lines(bint first, int order, Materials mats, double[:, :] vol, SweepFaces faces,
                    double* av, double* room, int* cl, Py_ssize_t rb0, Py_ssize_t rb1,
                    double[:, :, ::1] prev) noexcept nogil
