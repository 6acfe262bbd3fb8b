"""The particle stages (docs/method.md, §2.2-2.4 of the paper): the Lagrangian move, formulas
(1)-(3) for each particle's thermodynamics, the particle sweeps of the remap and the merge.
Bodies take (solver, dt, first)."""
from __future__ import annotations

import numpy as np

from .. import _particles, _plagrange, _pmerge, _psweep
from ..parallel import particles as pparticles


def move(solver, dt, first):
    """The move with the step's new node velocity (that of time n without gas dynamics)."""
    s, g, P, spec = solver.state, solver.state.geom, solver.part, solver.scene.particles
    ux1, uy1 = (solver.ws.ux1, solver.ws.uy1) if solver.setup.gas else (s.ux, s.uy)
    _plagrange.move(dt, P.kernel_arrays(), P.n, s.ux, s.uy, ux1, uy1, g.xn, g.yn,
                    solver.ws.pwork, spec.lam_range[0], spec.lam_range[1],
                    spec.momentum_correction)


def thermo(solver, dt, first):
    """Formulas (1)-(3) from each material's Lagrangian change in each cell."""
    s, g, P, ws = solver.state, solver.state.geom, solver.part, solver.ws
    vf0, rho0, e0 = ws.vf0, ws.rho0, ws.e0
    dV = (ws.vfx[:, 1:] - ws.vfx[:, :-1]) + (ws.vfy[1:, :] - ws.vfy[:-1, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        r_ratio = np.where(rho0 > 0, s.rho_m / np.where(rho0 > 0, rho0, 1.0), 1.0)
        v_ratio = np.where(vf0 > 0, s.vf * (g.vol + dV) / (vf0 * g.vol), 1.0)
    de = s.e_m - e0
    s.books.ke_floor_added += _plagrange.thermo(P.kernel_arrays(), P.n, r_ratio, de, v_ratio,
                                                solver.setup.ke_floor_m)


def sweep_grids(state, ws, setup, part):
    """The particle sweep's grid-side arrays per direction (_particles.SweepGrid; the y
    sweep's are the transposed views)."""
    s, g = state, state.geom
    T = lambda a: a.swapaxes(-1, -2)
    x = dict(vf=s.vf, rho_m=s.rho_m, e_m=s.e_m, rho=s.rho, e=s.e, own=ws.vfx, other=ws.vfy,
             vol=g.vol, mf=ws.mfx, ef=ws.efx, fv=ws.fx[0], fm=ws.fx[1], fe=ws.fx[2],
             pfm=ws.pfx, has_p=ws.has_p, pband=s.pband, pV=ws.psum[0], pM=ws.psum[1],
             pE=ws.psum[2], gone=ws.pgone, ratio=ws.pratio, hg=part.hg, hf=ws.hfx, hp=ws.hp)
    y = {k: T(a) for k, a in x.items()}
    y.update(own=ws.vfy.T, other=ws.vfx.T, mf=ws.mfy.T, ef=ws.efy.T, fv=T(ws.fy[0]),
             fm=T(ws.fy[1]), fe=T(ws.fy[2]), pfm=T(ws.pfy), hf=T(ws.hfy))
    common = dict(is_pmat=setup.is_pmat, hmax=setup.hist_max)
    ones_x = np.ones_like(g.xc)  # the y sweep's odiv
    void = setup.void_m
    return {"x": _particles.SweepGrid(0, False, g.G, void, edges=g.xn, ocent=g.yc, owid=g.dyc,
                                      odiv=g.rc, **x, **common),
            "y": _particles.SweepGrid(1, not g.planar, g.G, void, edges=g.yn, ocent=g.xc,
                                      owid=g.dxc, odiv=ones_x, **y, **common)}


def _sweep(solver, direction, first):
    g, P, c = solver.state.geom, solver.part, solver.setup
    nfaces = (g.ny + 2 * g.G + 1) * (g.nx + 2 * g.G + 1)
    # a sweep splits each particle at most once at each face of its cell, makes at most
    # FACE_ROOM slabs a face where the flux needs more and one particle a face per material
    # entering on particles (conflict b): room for that (the kernel checks)
    P.ensure(2 * P.n + (_psweep.SWEEP_FACE_ROOM + c.nmat) * nfaces)
    n_old, next_id = P.n, P.next_id
    P.n, P.next_id = _psweep.particle_sweep(
        solver.sweep_grids[direction], P.kernel_arrays(), solver.ws.pwork, P.n, P.next_id,
        first, c.order, c.method_code, *c.lines[direction],
        c.method_code == _particles.Method.MPM or c.gas)
    if not solver.domain.whole:  # over MPI: the ids one process gives (parallel.particles)
        P.next_id = pparticles.number_made(solver, direction, n_old, next_id)
    drop_outside(solver)
    if not solver.domain.whole:
        pparticles.in_order(P)  # the neighbours' particles that came over the edges


def sweep_x(solver, dt, first):
    _sweep(solver, "x", first)


def sweep_y(solver, dt, first):
    _sweep(solver, "y", first)


def drop_outside(solver):
    """Particles that left through an open side: booked per material and side, removed."""
    g, P = solver.state.geom, solver.part
    n = P.n
    pk, pi = P.pk[:n], P.pi[:n]
    out = [pi < g.G, pi >= g.G + g.nx, pk < g.G, pk >= g.G + g.ny]
    gone = out[0] | out[1] | out[2] | out[3]
    # in a ghost cell (booked by the face fluxes, pfx / pfy) or deleted into the grid form
    # (conflict a): their volume is 0 now
    dead = gone | (P.vol[:n] <= 0)
    if dead.any():
        P.keep(~dead)


def merge(solver, dt, first):
    """Merging (§7): pieces that form a box, one state's boxes re-partitioned, small
    particles, the cap (_pmerge.merge)."""
    g, P, spec = solver.state.geom, solver.part, solver.scene.particles
    merged = _pmerge.merge(P.kernel_arrays(), P.n, solver.ws.pwork, g.xn, g.yn, g.vol,
                           spec.merge_distance, spec.min_volume, spec.nmax,
                           solver.setup.hist_max, not g.planar,
                           solver.scene.method == "mpm")
    if merged:
        P.keep(P.vol[:P.n] > 0)


def count(solver, dt, first):
    """The run's particle count (over MPI every rank's summed: solver.n_particles, for the
    progress bar) and the largest so far (after the step's last particle stage)."""
    solver.n_particles = pparticles.total(solver)
    solver.state.books.n_max = max(solver.state.books.n_max, solver.n_particles)


def ghost_copies(solver, dt, first, axis):
    """The body of a particle halo stage (stages.halo_particles): copies of the neighbours'
    particles next to the block's edges along the sweep (parallel.particles; one process:
    nothing)."""
    pparticles.ghost_copies(solver, axis)
