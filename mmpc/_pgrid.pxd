# The particle sweep's history in grid form (cimported by _psweep.pyx): the grid copy of a
# particle material's history variables in a cell where the material is in grid form.

from mmpc._particles cimport no_value


cdef inline void grid_history(double[:, :, :, :] hg, double[:, :, :, :] hf,
                              double[:, :, :, :] hp, int[::1] hmax, Py_ssize_t nh,
                              Py_ssize_t m, Py_ssize_t r, Py_ssize_t j, double M0, double M1,
                              bint in_left, bint in_right, bint deleted) noexcept nogil:
    """The grid copy of material m's history in cell (r, j) after the sweep: mass-weighted
    (the old content M0, the face fluxes, the particles deleted into it; new mass M1) or the
    max over what the cell kept and what came in."""
    cdef Py_ssize_t v
    cdef double val
    for v in range(nh):
        if hmax[v]:
            val = hg[v, m, r, j] if M0 > 0.0 else no_value()
            if in_left and hf[v, m, r, j] > val:
                val = hf[v, m, r, j]
            if in_right and hf[v, m, r, j + 1] > val:
                val = hf[v, m, r, j + 1]
            if deleted and hp[v, m, r, j] > val:
                val = hp[v, m, r, j]
            if val > no_value():
                hg[v, m, r, j] = val
        else:
            val = hg[v, m, r, j] * M0 + hf[v, m, r, j] - hf[v, m, r, j + 1]
            if deleted:
                val += hp[v, m, r, j]
            hg[v, m, r, j] = val / M1
