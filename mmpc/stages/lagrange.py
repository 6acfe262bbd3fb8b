"""The Lagrangian stage (docs/method.md): EOS, viscosity and dt at time n; the PdV predictor,
the acceleration, the face volume fluxes and the PdV corrector. Without gas dynamics: the
frozen field's Courant limit, its face fluxes and the compression it makes. A pure Lagrangian
run's moving mesh (mmpc/moving_mesh.py) has its own two stages here. Every body takes
(solver, dt, first) and updates the index ranges solver.setup.cells / nodes."""
from __future__ import annotations

import numpy as np

from .. import _lagrange, _multi, _plagrange
from ..paint import node_velocity

UNSTEADY_SAMPLES = 101  # times at which a time-dependent frozen field's Courant limit is taken


# ------------------------------------------------------------------ with gas dynamics
def eos_viscosity_dt(solver, dt=None, first=False):
    """EOS, viscosity and the stable dt at time n (interior cells)."""
    s, c, ws = solver.state, solver.setup, solver.ws
    k0, k1, i0, i1 = c.cells
    if c.per_material:
        _multi.eos_mm(s.vf, s.rho_m, s.e_m, c.eosp, ws.pm, s.p, s.cs, k0, k1, i0, i1)
    dt, control, k, i = _lagrange.eos_visc_dt(
        s.rho, s.e, s.p, s.cs, s.q, s.ux, s.uy, c.axes, c.eos, c.dt_params,
        k0, k1, i0, i1, not c.per_material, solver.threads)
    solver.dt_control_last = (_lagrange.DT_CONTROL_NAMES[control], k, i)
    return dt


def pdv_predict(solver, dt, first):
    s, c = solver.state, solver.setup
    if c.per_material:  # the equal-divergence closure
        _multi.pdv_mm_predict(dt, _multi.Materials.of(s), solver.ws.eos_mm, s.q, s.ux, s.uy,
                              c.axes, s.p, *c.cells)
    else:
        _lagrange.pdv_predict(dt, s.rho, s.e, s.p, s.q, s.ux, s.uy, c.axes, c.eos, *c.cells,
                              solver.threads)


def accelerate(solver, dt, first):
    s, ws = solver.state, solver.ws
    _lagrange.accelerate(dt, s.rho, s.p, s.q, s.ux, s.uy, ws.ux1, ws.uy1, solver.setup.axes,
                         *solver.setup.nodes, solver.threads)


def face_fluxes(solver, dt, first):
    s, ws = solver.state, solver.ws
    _lagrange.face_fluxes(dt, s.ux, s.uy, ws.ux1, ws.uy1, solver.setup.axes, ws.vfx, ws.vfy,
                          solver.threads)


def save_materials(solver, dt, first):
    """Each material's cell state before the corrector (particles_thermo's reference)."""
    s, ws = solver.state, solver.ws
    ws.vf0[...] = s.vf
    ws.rho0[...] = s.rho_m
    ws.e0[...] = s.e_m


def pdv_correct(solver, dt, first):
    s, c, ws = solver.state, solver.setup, solver.ws
    if c.per_material:
        _multi.pdv_mm_correct(_multi.Materials.of(s), ws.eos_mm, s.q, ws.vfx, ws.vfy, c.axes,
                              *c.cells)
    else:
        _lagrange.pdv_correct(s.rho, s.e, s.p, s.q, ws.vfx, ws.vfy, c.axes, s.rho, s.e, *c.cells,
                              solver.threads)


# ------------------------------------------------------------------ without gas dynamics
def advection_dt(solver, dt=None, first=False):
    """The Courant limit of the frozen velocity field (it never changes: computed once). For a
    time-dependent one, f(x, y, t), the largest |u| at each node over UNSTEADY_SAMPLES times
    from 0 to t_end."""
    if solver.advection_limit is not None:
        return solver.advection_limit
    s, g, scene = solver.state, solver.state.geom, solver.scene
    cfl = scene.control.cfl
    I = g.interior
    dts = []
    fields = (s.ux, s.uy)
    if solver.unsteady:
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
    solver.advection_limit = float(min(min(dts), 1e300))
    return solver.advection_limit


def frozen_velocity(solver, dt, first):
    """A time-dependent frozen field at the step's middle (second order in time)."""
    s, g = solver.state, solver.state.geom
    s.ux[...], s.uy[...] = node_velocity(solver.scene, g, s.t + 0.5 * dt)


def frozen_face_fluxes(solver, dt, first):
    s, ws = solver.state, solver.ws
    _lagrange.face_fluxes(dt, s.ux, s.uy, s.ux, s.uy, solver.setup.axes, ws.vfx, ws.vfy,
                          solver.threads)


def advect_compression(solver, dt, first):
    """Where the frozen field is not divergence-free on the grid (a rotation beside a wall, an
    axial flow in r-z), the material is compressed or expanded by it first, mass kept (rho *=
    V / (V + dV), particles too), as the Lagrangian stage would: the sweeps start from the
    Lagrangian volume V + dV."""
    s, g, ws, c = solver.state, solver.state.geom, solver.ws, solver.setup
    dV = (ws.vfx[:, 1:] - ws.vfx[:, :-1]) + (ws.vfy[1:, :] - ws.vfy[:-1, :])
    if not np.any(dV[g.interior] != 0.0):
        return
    ratio = g.vol / (g.vol + dV)
    ratio[~np.isfinite(ratio)] = 1.0
    s.rho[...] *= ratio
    if c.per_material:
        s.rho_m[...] *= ratio[None]
    if solver.scene.particles.active:
        P = solver.part
        r3 = np.ascontiguousarray(np.broadcast_to(ratio, (c.nmat,) + ratio.shape))
        _plagrange.thermo(P.kernel_arrays(), P.n, r3, np.zeros_like(r3), 1.0 / r3, c.ke_floor_m)


# ------------------------------------------------------------------ the moving mesh
def mesh_eos_viscosity_dt(solver, dt=None, first=False):
    return solver.moving_mesh.stable_dt()


def mesh_predict(solver, dt, first):
    solver.moving_mesh.predict(dt)


def mesh_forces(solver, dt, first):
    solver.moving_mesh.forces(dt)


def mesh_move(solver, dt, first):
    solver.moving_mesh.move(dt)


def mesh_energy(solver, dt, first):
    """The energy update; the state's fields then follow the mesh (outputs, checks)."""
    solver.moving_mesh.energy(dt)
    solver.moving_mesh.sync(solver.state)
