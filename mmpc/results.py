"""What a run gives back and writes: the Result and Snapshot objects, the snapshot arrays
(interior only), the VTK series of a run folder, the totals and summary.json's contents."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import io
from .solver import Solver
from .scene import Scene
from .stages.boundaries import SIDES
from .analysis import cell_pressure
from .state import State, cell_total


@dataclass
class Result:
    """A finished run: the final state, the summary (summary.json's contents) and the step
    object; fields(), particles() and to_pyvista() give its arrays without ghost cells."""
    state: State
    summary: dict
    solver: Solver = field(repr=False)

    def fields(self) -> dict:
        """Interior arrays by name (copies): cell arrays (ny, nx) as in the grid snapshots,
        `velocity` at the nodes (ny+1, nx+1, 3)."""
        return fields_of(self.solver)

    def particles(self) -> dict:
        """The particles' arrays by name (x, y and those of particles_NNNN.vtp); empty
        arrays for a run without particles."""
        return particles_of(self.solver)

    def to_pyvista(self):
        """(grid, particles): a pyvista RectilinearGrid (StructuredGrid for a moving mesh)
        with the cell and point arrays, and a PolyData of the particles (None without)."""
        return to_pyvista(self.solver)


def particle_arrays(part, state: State, origin=None):
    """Point arrays of the particle cloud (docs/method.md, "Particles as boxes"); cell_i,
    cell_j: the 0-based interior indices of the cell holding each particle (a split part on a
    face cannot be placed by its position), in the whole grid (origin: the first cell of the
    block whose indices the store's are, (0, 0) for the whole grid's; default the state's)."""
    g, n = state.geom, part.n
    G, (k0, i0) = g.G, (g.origin if origin is None else origin)
    arrays = {
        "material": part.mat[:n], "volume": part.vol[:n], "density": part.rho[:n],
        "specific_internal_energy": part.e[:n], "mass": part.rho[:n] * part.vol[:n],
        "id": part.pid[:n], "lineage": part.lin[:n],
        "cell_i": part.pi[:n] - G + i0, "cell_j": part.pk[:n] - G + k0,
        "box_width_x": part.wx[:n], "box_width_y": part.wy[:n]}
    for v, hname in enumerate(part.history):  # Lagrangian history (mmpc.history)
        arrays[hname] = part.h[v, :n]
    return arrays


def snapshot_fields(state: State, scene: Scene):
    """Cell and point arrays of the contract (interior only)."""
    g = state.geom
    I = g.interior
    cells = {
        "density": state.rho[I],
        "pressure": cell_pressure(state, scene),
        "specific_internal_energy": state.e[I],
    }
    for m, mat in enumerate(scene.materials):
        cells[f"vf_{mat.name}"] = state.vf[m][I]
        cells[f"density_{mat.name}"] = state.rho_m[m][I]
    N = g.interior_nodes
    vel = np.zeros(state.ux[N].shape + (3,))
    vel[..., 0] = state.ux[N]
    vel[..., 1] = state.uy[N]
    return cells, {"velocity": vel}


def material_totals(state: State, total, ke_cell):
    """Per material of a state of several (mass, energy): internal energy plus the material's
    mass share of each cell's kinetic energy ke_cell (state.kinetic_energy_cells()). total: as
    State.mass's (Domain.cell_sum on a rank's block)."""
    g = state.geom
    I = g.interior
    m_cell = (state.rho * g.vol)[I]
    out = []
    for m in range(state.nmat):
        mm = (state.vf[m] * state.rho_m[m])[I] * g.vol[I]
        share = np.where(m_cell > 0, mm / np.where(m_cell > 0, m_cell, 1.0), 0.0)
        out.append((state.material_mass(m, total),
                    state.material_internal_energy(m, total) + cell_total(total, share * ke_cell)))
    return out


class Output:
    """The VTK series of one run folder. domain: the run's decomposition (Solver.domain);
    with N > 1 ranks each rank writes its block's piece of a grid snapshot
    (grid_NNNN/piece_R.vtr) and rank 0 the snapshot's parallel index grid_NNNN.pvtr, which
    run.pvd lists; one process (None, or the 1 x 1 decomposition) writes grid_NNNN.vtr."""

    def __init__(self, out: Path, entries=None, domain=None):
        self.out = out
        self.entries = list(entries or [])
        self.domain = domain if domain is not None and not domain.whole else None

    def write(self, state, scene, part=None, mesh=None, particles=False):
        """The snapshot of `state`: the whole grid's with one process, this rank's block
        under N > 1 ranks (collective there; part: the run's particles on rank 0, gathered,
        None on the others; particles: the run has them)."""
        if self.domain is not None:
            return self._write_pieces(state, scene, part, particles)
        g = state.geom
        j = len(self.entries)
        name = f"grid_{j:04d}.vts" if mesh is not None else f"grid_{j:04d}.vtr"
        cells, points = snapshot_fields(state, scene)
        names = [m.name for m in scene.materials]
        pname = ""
        if part is not None:
            pname = f"particles_{j:04d}.vtp"
            io.write_points(self.out / pname, part.x[:part.n], part.y[:part.n],
                            particle_arrays(part, state), time=state.t, names=names)
        if mesh is not None:  # a pure Lagrangian run: the moved mesh
            io.write_structured(self.out / name, mesh.X, mesh.Y, cells, points, time=state.t,
                                names=names)
        else:
            io.write_grid(self.out / name, g.xn[g.interior_nodes[1]], g.yn[g.interior_nodes[0]],
                          cells, points, time=state.t, names=names)
        self.entries.append((state.t, name, pname))
        io.write_pvd(self.out / "run.pvd", self.entries)

    def _write_pieces(self, state, scene, part=None, particles=False):
        """Every rank its block's piece (interior cells, and the nodes on its edges, which a
        neighbouring piece shares: VTK's extents overlap by one point), then, once all are
        written, rank 0 the index, the run's particles (part: gathered, in the run's order;
        one .vtp, the one process's: pyvista reads no .pvtp) and run.pvd (a run killed between
        the two lists only whole snapshots)."""
        d, g = self.domain, state.geom
        j = len(self.entries)
        name, folder = f"grid_{j:04d}.pvtr", f"grid_{j:04d}"
        pname = f"particles_{j:04d}.vtp" if particles else ""
        cells, points = snapshot_fields(state, scene)
        names = [m.name for m in scene.materials]
        k0, i0 = d.block[:2]
        piece = f"{folder}/piece_{d.rank}.vtr"

        def mine():
            (self.out / folder).mkdir(exist_ok=True)
            io.write_grid(self.out / piece, g.xn[g.interior_nodes[1]],
                          g.yn[g.interior_nodes[0]], cells, points, time=state.t,
                          names=names, origin=(i0, k0))
            if part is not None:  # (rank 0)
                io.write_points(self.out / pname, part.x[:part.n], part.y[:part.n],
                                particle_arrays(part, state, origin=(0, 0)), time=state.t,
                                names=names)
        d.each(mine)
        self.entries.append((state.t, name, pname))

        def index():
            pieces = []
            for r in range(d.size):
                rk0, ri0, rny, rnx = d.blocks.block(r)
                pieces.append((io.piece_extent((ri0, rk0), rnx, rny), f"{folder}/piece_{r}.vtr"))
            io.write_pgrid(self.out / name, scene.grid.nx, scene.grid.ny, pieces, cells, points)
            io.write_pvd(self.out / "run.pvd", self.entries)
        d.each(index if d.root else lambda: None)  # (rank 0's failure stops every rank)



@dataclass
class Snapshot:
    """The state at an output time (on_output's argument): valid during the call only."""
    t: float
    solver: Solver = field(repr=False)

    def fields(self):
        return fields_of(self.solver)

    def particles(self):
        return particles_of(self.solver)


def fields_of(solver: Solver) -> dict:
    """Interior arrays by name, copies: the snapshot's cell arrays (ny, nx) and the node
    velocity (ny+1, nx+1, 3)."""
    cells, points = snapshot_fields(solver.state, solver.scene)
    return {k: np.array(v) for k, v in {**cells, **points}.items()}


def particles_of(solver: Solver) -> dict:
    """The particles' point arrays (x, y and those of particles_NNNN.vtp), copies; empty
    arrays without particles."""
    part = solver.part
    if part is None:
        return {"x": np.zeros(0), "y": np.zeros(0)}
    out = {"x": part.x[:part.n].copy(), "y": part.y[:part.n].copy()}
    out.update({k: np.array(v) for k, v in particle_arrays(part, solver.state).items()})
    return out



def totals(solver: Solver, total=None):
    """(mass, total energy, per material (mass, energy)) of the grid; total: as State.mass's
    (Domain.cell_sum: on every rank of a run over MPI, collective)."""
    s = solver.state
    ke_cell = s.kinetic_energy_cells()  # (once: the grid's and the materials' totals)
    mass = s.mass(total)
    energy = s.internal_energy(total) + cell_total(total, ke_cell)
    if s.nmat == 1:  # the material's totals are the grid's
        return mass, energy, [(mass, energy)]
    return mass, energy, material_totals(s, total, ke_cell)


def end_measures(solver: Solver, local: bool = False) -> dict:
    """What the summary reads of the whole grid besides the case's analysis, made from each
    rank's block (collective; one process: from its state): the totals (Domain.cell_sum, as
    the start's), the interior density's extremes and the particle count (None: no
    particles). local: this rank's own alone, nothing collective (a run that broke)."""
    from .parallel.particles import total
    s, d = solver.state, solver.domain
    rho = s.rho[s.geom.interior]
    lo, hi = float(rho.min()), float(rho.max())
    if local:
        return {"totals": totals(solver), "density": (lo, hi),
                "particles": solver.part.n if solver.part is not None else None}
    return {"totals": totals(solver, d.cell_sum), "density": d.extremes(lo, hi),
            "particles": total(solver) if solver.part is not None else None}


def summary(solver: Solver, scene: Scene, *, case, wall, interrupted, totals0, n_initial,
            analyse=None, monitor=None, command=None, stopped_by=None,
            measures=None) -> dict:
    """summary.json's contents (docs: the contract); analyse's failure is recorded, not raised.
    measures: end_measures(solver) (under MPI made by every rank; solver is then rank 0's
    whole run); None: from solver's state alone (a run that broke: its rank's own)."""
    s = solver.state
    mass0, energy0, mat0 = totals0
    if measures is None:
        measures = end_measures(solver, local=True)
    mass, energy, mat = measures["totals"]
    n_part = measures["particles"]
    part = n_part is not None
    pcount = {"initial": n_initial, "final": n_part if part else 0,
              "max": solver.n_max if part else 0}
    out_m = solver.mass_out_m
    ana, failed = {}, None
    if analyse is not None and not interrupted:
        try:
            ana = analyse(s, scene)
        except Exception as e:  # the summary is kept, the failure recorded in it
            failed = f"{type(e).__name__}: {e}"
        except SystemExit as e:  # (not an Exception: it would end mmpc with its status)
            failed = f"analyse() called sys.exit({e.code!r})"
    if monitor is not None:
        ana.setdefault("diagnostics", {}).update(monitor.diagnostics())
    summary = {
        "case": case or scene.name, "method": scene.method,
        "geometry": scene.grid.geometry,
        "nx": scene.grid.nx, "ny": scene.grid.ny, "t_end": scene.control.t_end, "t": s.t,
        "steps": s.step, "wall_s": round(wall, 4), "complete": not interrupted,
        "params": dict(scene.params),
        "effects": {"gas_dynamics": solver.gas, "why": solver.gas_reason,
                    "viscosity": scene.effects.viscosity},
        "materials": [{
            "name": m.name,
            "particles": (scene.particles.coverage
                          if part and m.name in scene.particles.materials
                          else "none"),
            "mass0": mat0[j][0], "mass": mat[j][0],
            "energy0": mat0[j][1], "energy": mat[j][1],
            "mass_out": dict(zip(SIDES, out_m[j].tolist())),
        } for j, m in enumerate(scene.materials)],
        "internal_energy_out": dict(zip(SIDES, solver.ie_out.tolist())),
        "total_energy0": energy0, "total_energy": energy,
        # energy the kinetic-energy return's floor added (Numerics.ke_floor; cold gas only)
        "energy_floor_added": solver.ke_floor_added,
        "particles": pcount,
        "density_min": measures["density"][0], "density_max": measures["density"][1],
        "errors": ana.get("errors", {}), "diagnostics": ana.get("diagnostics", {}),
        "stages": solver.timer.report(),
        "threads": solver.threads,  # of the line-parallel sweeps (the results do not depend on it)
        # what limited the last step (sound, velocity or divergence) and in which cell [k, i]
        "dt_control": _dt_control(solver),
    }
    summary.update(provenance(command))
    if failed:
        summary["analyse_failed"] = failed
    if stopped_by:
        summary["stopped_by"] = stopped_by
    return summary


def provenance(command=None) -> dict:
    """What made the run: mmpc's version, the git commit of a checkout (when known), and the
    command line (None from Python)."""
    import subprocess
    from . import __version__
    commit = None
    root = Path(__file__).resolve().parent.parent
    if (root / ".git").exists():
        try:
            r = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                               capture_output=True, text=True, timeout=5)
            commit = r.stdout.strip() or None
        except (OSError, subprocess.SubprocessError):
            pass
    return {"mmpc_version": __version__, "git_commit": commit,
            "command": list(command) if command is not None else None}


def to_pyvista(solver: Solver):
    """The run's state as pyvista objects (Result.to_pyvista)."""
    import pyvista as pv
    s = solver.state
    g = s.geom
    cells, points = snapshot_fields(s, solver.scene)
    if solver.moving_mesh is not None:
        mesh = solver.moving_mesh
        X, Y = mesh.X, mesh.Y  # (ny+1, nx+1); transposed, pyvista's points run x fastest
        grid = pv.StructuredGrid(X.T, Y.T, np.zeros_like(X.T))
    else:
        grid = pv.RectilinearGrid(g.xn[g.interior_nodes[1]], g.yn[g.interior_nodes[0]],
                                  np.zeros(1))
    for k, v in cells.items():  # x fastest, as in the snapshots
        grid.cell_data[k] = np.asarray(v).ravel()
    for k, v in points.items():
        v = np.asarray(v)
        grid.point_data[k] = v.reshape(-1, v.shape[-1]) if v.ndim == 3 else v.ravel()
    grid.field_data["TimeValue"] = [s.t]
    cloud = None
    if solver.part is not None:
        p = particles_of(solver)
        xyz = np.column_stack([p["x"], p["y"], np.zeros(len(p["x"]))])
        cloud = pv.PolyData(xyz)
        for k, v in p.items():
            if k not in ("x", "y"):
                cloud.point_data[k] = v
        cloud.field_data["TimeValue"] = [s.t]
    return grid, cloud


def _dt_control(solver):
    c = solver.dt_control
    if c is None:
        return None
    name, k, i = c
    # the moving mesh's indices have no ghosts
    off = 0 if solver.moving_mesh is not None else solver.state.geom.G
    return {"control": name, "cell": [int(k) - off, int(i) - off]}  # interior [j, i]
