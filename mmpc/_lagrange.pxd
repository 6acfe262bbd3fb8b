# The Lagrangian-stage kernels' shared types (defined in _lagrange.pyx; _lagmesh cimports them).

cpdef enum DtControl:
    # what limited the stable time step (eos_visc_dt's limiting cell; CloverLeaf's dt_control)
    DT_SOUND = 0       # the Courant limit, the sound speed (with the viscosity) dominating
    DT_VELOCITY = 1    # the Courant limit, the flow speed dominating
    DT_DIVERGENCE = 2  # the relative volume change (dvol_max)


ctypedef struct DtParams:
    # the viscosity and the time-step limits (Numerics, Control.cfl, Effects.viscosity)
    double q_quad      # quadratic viscosity coefficient
    double q_lin       # linear viscosity coefficient
    double cfl         # Courant number
    double dvol_max    # the largest relative volume change of a cell in a step
    bint viscosity     # the artificial viscosity on


cdef class GridAxes:
    # the fixed rectilinear grid's 1-D factors (see _lagrange.pyx's layout)
    cdef double[::1] dxc, dyc, rc, ry
