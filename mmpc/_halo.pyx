# Boundary (ghost-layer) kernels. Sides are numbered 0 left, 1 right, 2 bottom, 3 top; each
# kernel takes a mode per side (CellMode, NodeMode) and a value per side (for the fixed modes).
# Each fills around a block given by its index ranges (Setup.cells, Setup.nodes: one rank's block,
# the whole grid on one process):
# x sides first over the block's rows, then y sides over its columns and the ghosts (fills corners).


cpdef enum CellMode:
    # a cell field's ghosts
    CELL_MIRROR = 0  # mirror (wall / symmetry / axis)
    CELL_COPY = 1    # copy of the boundary cell (zero gradient: outflow)
    CELL_FIXED = 2   # fixed value (inflow state, boundary pressure)
    CELL_SKIP = 3    # left as it is (a side whose ghosts another rank's block gives, or the
                     # other direction's sides: mmpc/parallel fills x sides, exchanges, then y)


cpdef enum NodeMode:
    # a node velocity component's boundary node and ghosts
    NODE_ODD = 0     # odd mirror, boundary node set to 0 (the normal component at a wall)
    NODE_EVEN = 1    # even mirror (the tangential component at a wall)
    NODE_COPY = 2    # copy of the boundary node (zero gradient)
    NODE_FIXED = 3   # fixed value on the boundary node and the ghosts (inflow)
    NODE_SKIP = 4    # left as it is (as CELL_SKIP)


def halo_cells(double[:, ::1] a, int[::1] mode, double[::1] val, Py_ssize_t k0, Py_ssize_t k1,
               Py_ssize_t i0, Py_ssize_t i1, int G):
    """The G ghost layers of a cell field around the block of cells [k0, k1) x [i0, i1)."""
    cdef Py_ssize_t k, i, j
    with nogil:
        for k in range(k0, k1):
            for j in range(G):
                # left: ghost i0-1-j
                if mode[0] == CELL_MIRROR:
                    a[k, i0 - 1 - j] = a[k, i0 + j]
                elif mode[0] == CELL_COPY:
                    a[k, i0 - 1 - j] = a[k, i0]
                elif mode[0] == CELL_FIXED:
                    a[k, i0 - 1 - j] = val[0]
                # right: ghost i1+j
                if mode[1] == CELL_MIRROR:
                    a[k, i1 + j] = a[k, i1 - 1 - j]
                elif mode[1] == CELL_COPY:
                    a[k, i1 + j] = a[k, i1 - 1]
                elif mode[1] == CELL_FIXED:
                    a[k, i1 + j] = val[1]
        for j in range(G):
            for i in range(i0 - G, i1 + G):
                if mode[2] == CELL_MIRROR:
                    a[k0 - 1 - j, i] = a[k0 + j, i]
                elif mode[2] == CELL_COPY:
                    a[k0 - 1 - j, i] = a[k0, i]
                elif mode[2] == CELL_FIXED:
                    a[k0 - 1 - j, i] = val[2]
                if mode[3] == CELL_MIRROR:
                    a[k1 + j, i] = a[k1 - 1 - j, i]
                elif mode[3] == CELL_COPY:
                    a[k1 + j, i] = a[k1 - 1, i]
                elif mode[3] == CELL_FIXED:
                    a[k1 + j, i] = val[3]


cdef inline void _node_side(double* u, Py_ssize_t st, int mode, double val, Py_ssize_t b,
                            Py_ssize_t s, int G) noexcept nogil:
    """One side of a line of nodes u[0], u[st], u[2 st], ... (a node row: st = 1; a node
    column: st = the rows' stride): ghost nodes b + s*(j+1), j < G; boundary node b; s = -1
    the low side (left, bottom), +1 the high side (right, top)."""
    cdef Py_ssize_t j
    if mode == NODE_ODD:
        u[b * st] = 0.0
        for j in range(G):
            u[(b + s * (j + 1)) * st] = -u[(b - s * (j + 1)) * st]
    elif mode == NODE_EVEN:
        for j in range(G):
            u[(b + s * (j + 1)) * st] = u[(b - s * (j + 1)) * st]
    elif mode == NODE_COPY:
        for j in range(G):
            u[(b + s * (j + 1)) * st] = u[b * st]
    elif mode == NODE_FIXED:
        u[b * st] = val
        for j in range(G):
            u[(b + s * (j + 1)) * st] = val


def halo_nodes(double[:, ::1] u, int[::1] mode, double[::1] val, Py_ssize_t k0, Py_ssize_t k1,
               Py_ssize_t i0, Py_ssize_t i1, int G):
    """One velocity component: the boundary nodes and G ghost layers of the block of nodes
    [k0, k1) x [i0, i1) (the boundary nodes are its first and last rows and columns)."""
    cdef Py_ssize_t k, i
    cdef Py_ssize_t row = u.strides[0] // sizeof(double)  # a node column's stride
    with nogil:
        for k in range(k0, k1):
            _node_side(&u[k, 0], 1, mode[0], val[0], i0, -1, G)
            _node_side(&u[k, 0], 1, mode[1], val[1], i1 - 1, 1, G)
        for i in range(i0 - G, i1 + G):
            _node_side(&u[0, i], row, mode[2], val[2], k0, -1, G)
            _node_side(&u[0, i], row, mode[3], val[3], k1 - 1, 1, G)
