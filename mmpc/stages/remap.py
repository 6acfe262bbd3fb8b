"""The remap (docs/method.md): per direction the cell advection (one material, or the
multi-material interface transport), the books of what left through the open sides, the
momentum advection and the return of the kinetic energy it lost. Bodies take (solver, dt,
first): first is the step's first sweep. The y sweep is the x kernels on transposed views."""
from __future__ import annotations

from .. import _multi, _plagrange, _remap


def advect_cells_x(solver, dt, first):
    s, ws, c = solver.state, solver.ws, solver.setup
    _remap.advect_cells(first, c.order, c.directions["x"], s.rho, s.e, ws.vfx, ws.vfy, ws.mfx,
                        ws.efx, solver.threads)


def advect_cells_y(solver, dt, first):
    s, ws, c = solver.state, solver.ws, solver.setup
    _remap.advect_cells(first, c.order, c.directions["y"], s.rho.T, s.e.T, ws.vfy.T, ws.vfx.T,
                        ws.mfy.T, ws.efy.T, solver.threads)


def advect_materials_x(solver, dt, first):
    s, ws = solver.state, solver.ws
    _multi.advect_mm(first, solver.setup.order, _multi.Materials.of(s), s.geom.vol,
                     ws.mm_faces["x"], ws.mm_work, *solver.setup.lines["x"])


def advect_materials_y(solver, dt, first):
    s, ws = solver.state, solver.ws
    _multi.advect_mm(first, solver.setup.order, _multi.Materials.of(s).transposed(), s.geom.vol.T,
                     ws.mm_faces["y"], ws.mm_work, *solver.setup.lines["y"])


def book_x(solver, dt, first):
    _book(solver, "x")


def book_y(solver, dt, first):
    _book(solver, "y")


def _book(solver, direction):
    """Mass (per material) and internal energy through the open sides in this sweep."""
    s, g, ws, b = solver.state, solver.state.geom, solver.ws, solver.state.books
    k, i = g.interior
    # the particles' mass flux beside the grid materials' (added on the side's faces only)
    parts = solver.scene.particles.active
    if direction == "x":
        sides = ((0, -1.0, (slice(None), k, g.G)), (1, 1.0, (slice(None), k, g.G + g.nx)))
        fm = ws.fx[1] if solver.setup.per_material else ws.mfx[None]
        pf = ws.pfx if parts else None
        fe = ws.efx[None]
    else:
        sides = ((2, -1.0, (slice(None), g.G, i)), (3, 1.0, (slice(None), g.G + g.ny, i)))
        fm = ws.fy[1] if solver.setup.per_material else ws.mfy[None]
        pf = ws.pfy if parts else None
        fe = ws.efy[None]
    sides = [(side, sign, idx) for side, sign, idx in sides if side in solver.setup.open_sides]
    if not sides:
        return
    # the whole side's rows, in the grid's order, on every rank (mmpc/parallel: one gather)
    sums = solver.domain.side_sums(
        [item for side, sign, idx in sides
         for item in ((side, fm[idx] + pf[idx] if parts else fm[idx], 1), (side, fe[idx], None))])
    for j, (side, sign, idx) in enumerate(sides):
        per_mat = sign * sums[2 * j]
        b.mass_out_m[:, side] += per_mat
        b.mass_out[side] += per_mat.sum()
        b.ie_out[side] += sign * sums[2 * j + 1]


def advect_mom_x(solver, dt, first):
    s, ws, c = solver.state, solver.ws, solver.setup
    _remap.advect_mom(first, c.order, c.ke_fix, c.directions["x"], ws.mom, s.rho, ws.ux1, ws.uy1,
                      ws.vfy, ws.mfx, ws.dk)


def advect_mom_y(solver, dt, first):
    s, ws, c = solver.state, solver.ws, solver.setup
    _remap.advect_mom(first, c.order, c.ke_fix, c.directions["y"], ws.mom, s.rho.T, ws.ux1.T,
                      ws.uy1.T, ws.vfx.T, ws.mfy.T, ws.dk.T)


def ke_to_cells(solver, dt, first):
    """The kinetic energy the momentum remap lost, back to the cells' (materials', particles')
    internal energy."""
    s, g, ws, c, b = solver.state, solver.state.geom, solver.ws, solver.setup, solver.state.books
    floor = c.ke_floor_m
    if c.per_material:
        b.ke_floor_added += _multi.ke_to_materials(ws.dk, s.vf, s.rho_m, s.e_m, s.e, g.vol,
                                                   floor, *c.cells)
        if solver.scene.particles.active:
            P = solver.part
            b.ke_floor_added += _plagrange.ke_to_particles(ws.dk, P.kernel_arrays(), P.n, floor)
    else:
        b.ke_floor_added += _remap.ke_to_cells(ws.dk, s.e, s.rho, g.vol, floor[0], *c.cells,
                                                ws.ke_rows, solver.threads)
