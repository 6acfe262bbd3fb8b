"""The Lagrangian stage (docs/method.md): EOS, viscosity and dt at time n; the PdV predictor,
the acceleration, the face volume fluxes and the PdV corrector. Without gas dynamics: the
frozen field's Courant limit, its face fluxes and the compression it makes. A pure Lagrangian
run's moving mesh (mmpc/moving_mesh.py) has its own two stages here. Every body takes
(solver, dt, first) and updates the index ranges solver.setup.cells / nodes."""
from __future__ import annotations

import numpy as np

from .. import _lagrange, _multi, _plagrange
from ..state import node_velocity

UNSTEADY_SAMPLES = 101  # times at which a time-dependent frozen field's Courant limit is taken


# ------------------------------------------------------------------ with gas dynamics
def eos_viscosity_dt(h, dt=None, first=False):
    """EOS, viscosity and the stable dt at time n (interior cells); p, q halos."""
    s, c, ws = h.state, h.setup, h.ws
    k0, k1, i0, i1 = c.cells
    if c.multi:
        _multi.eos_mm(s.vf, s.rho_m, s.e_m, c.eosp, ws.pm, s.p, s.cs, k0, k1, i0, i1)
    dt, control, k, i = _lagrange.eos_visc_dt(
        s.rho, s.e, s.p, s.cs, s.q, s.ux, s.uy, c.axes, c.eos, c.dt_params,
        k0, k1, i0, i1, not c.multi)
    h.dt_control_last = (_lagrange.DT_CONTROL_NAMES[control], k, i)
    h.halos.cells("p", "q")
    return dt


def pdv_predict(h, dt, first):
    s, c = h.state, h.setup
    if c.multi:  # the equal-divergence closure
        _multi.pdv_mm_predict(dt, _multi.Materials.of(s), h.ws.eos_mm, s.q, s.ux, s.uy, c.axes,
                              s.p, *c.cells)
    else:
        _lagrange.pdv_predict(dt, s.rho, s.e, s.p, s.q, s.ux, s.uy, c.axes, c.eos, *c.cells)
    h.halos.cells("p")


def accelerate(h, dt, first):
    s, ws = h.state, h.ws
    _lagrange.accelerate(dt, s.rho, s.p, s.q, s.ux, s.uy, ws.ux1, ws.uy1, h.setup.axes,
                         *h.setup.nodes)
    h.halos.nodes(ws.ux1, ws.uy1)


def face_fluxes(h, dt, first):
    s, ws = h.state, h.ws
    _lagrange.face_fluxes(dt, s.ux, s.uy, ws.ux1, ws.uy1, h.setup.axes, ws.vfx, ws.vfy)


def save_materials(h, dt, first):
    """Each material's cell state before the corrector (particles_thermo's reference)."""
    s, ws = h.state, h.ws
    ws.vf0[...] = s.vf
    ws.rho0[...] = s.rho_m
    ws.e0[...] = s.e_m


def pdv_correct(h, dt, first):
    s, c, ws = h.state, h.setup, h.ws
    if c.multi:
        _multi.pdv_mm_correct(_multi.Materials.of(s), ws.eos_mm, s.q, ws.vfx, ws.vfy, c.axes,
                              *c.cells)
    else:
        _lagrange.pdv_correct(s.rho, s.e, s.p, s.q, ws.vfx, ws.vfy, c.axes, s.rho, s.e, *c.cells)


def cell_halos(h, dt, first):
    """The cells' halos after the Lagrangian stage (rho, e and every material's fields)."""
    h.halos.cells("rho", "e", *h.halos.materials())


# ------------------------------------------------------------------ without gas dynamics
def advection_dt(h, dt=None, first=False):
    """The Courant limit of the frozen velocity field (it never changes: computed once). For a
    time-dependent one, f(x, y, t), the largest |u| at each node over UNSTEADY_SAMPLES times
    from 0 to t_end."""
    if h.advection_limit is not None:
        return h.advection_limit
    s, g, scene = h.state, h.state.geom, h.scene
    cfl = scene.control.cfl
    I = g.interior
    dts = []
    fields = (s.ux, s.uy)
    if h.unsteady:
        fields = [np.abs(f) for f in fields]
        for t in np.linspace(0.0, scene.control.t_end, UNSTEADY_SAMPLES):
            for f, u in zip(fields, node_velocity(scene, g, t)):
                np.maximum(f, np.abs(u), out=f)
    for u, w in zip(fields, (g.dxc[None, I[1]], g.dyc[I[0], None])):
        a = np.abs(u)
        m = np.maximum(np.maximum(a[:-1, :-1], a[:-1, 1:]), np.maximum(a[1:, :-1], a[1:, 1:]))
        m = m[I]
        with np.errstate(divide="ignore"):
            dts.append(np.where(m > 0, cfl * w / np.where(m > 0, m, 1.0), np.inf).min())
    h.advection_limit = float(min(min(dts), 1e300))
    return h.advection_limit


def frozen_velocity(h, dt, first):
    """A time-dependent frozen field at the step's middle (second order in time)."""
    s, g = h.state, h.state.geom
    s.ux[...], s.uy[...] = node_velocity(h.scene, g, s.t + 0.5 * dt)
    h.halos.nodes(s.ux, s.uy)


def frozen_face_fluxes(h, dt, first):
    s, ws = h.state, h.ws
    _lagrange.face_fluxes(dt, s.ux, s.uy, s.ux, s.uy, h.setup.axes, ws.vfx, ws.vfy)


def advect_compression(h, dt, first):
    """Where the frozen field is not divergence-free on the grid (a rotation beside a wall, an
    axial flow in r-z), the material is compressed or expanded by it first, mass kept (rho *=
    V / (V + dV), particles too), as the Lagrangian stage would: the sweeps start from the
    Lagrangian volume V + dV."""
    s, g, ws, c = h.state, h.state.geom, h.ws, h.setup
    dV = (ws.vfx[:, 1:] - ws.vfx[:, :-1]) + (ws.vfy[1:, :] - ws.vfy[:-1, :])
    if not np.any(dV[g.interior] != 0.0):
        return
    ratio = g.vol / (g.vol + dV)
    ratio[~np.isfinite(ratio)] = 1.0
    s.rho[...] *= ratio
    if c.multi:
        s.rho_m[...] *= ratio[None]
    if h.scene.particles.active:
        P = h.part
        r3 = np.ascontiguousarray(np.broadcast_to(ratio, (c.nmat,) + ratio.shape))
        _plagrange.thermo(P.kernel_arrays(), P.n, r3, np.zeros_like(r3), 1.0 / r3, c.ke_floor_m)
    h.halos.cells("rho", *h.halos.materials("rho_m"))


# ------------------------------------------------------------------ the moving mesh
def mesh_eos_viscosity_dt(h, dt=None, first=False):
    return h.moving_mesh.stable_dt()


def mesh_predict(h, dt, first):
    h.moving_mesh.predict(dt)


def mesh_forces(h, dt, first):
    h.moving_mesh.forces(dt)


def mesh_move(h, dt, first):
    h.moving_mesh.move(dt)


def mesh_energy(h, dt, first):
    """The energy update; the state's fields then follow the mesh (outputs, checks)."""
    h.moving_mesh.energy(dt)
    h.moving_mesh.sync(h.state)
