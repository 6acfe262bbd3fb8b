"""A pure Lagrangian run (Effects(remap=False)): the staggered Lagrangian stage of the paper
§2.1 on a mesh that moves with the flow, no remap. The kernels are in _lagmesh.pyx.

Step (predictor-corrector, as the fixed-grid step): EOS, viscosity and dt at time n; the
predictor moves the nodes half a step with u^n and gives p at n+1/2 (PdV with p^n + q^n);
corner forces f_ca = (p + q) dA_c/dx_a at the predicted mesh accelerate the nodes; the mesh
moves with the time-centred velocity; a viscous hourglass force (Numerics.hourglass x rho c
sqrt(A) on the mode (1, -1, 1, -1) of the corner velocities, which one pressure per cell cannot
resist) damps the checkerboard; planar runs update e by the work of the same corner forces on
the same velocities (so total energy is conserved to round-off, the hourglass work included),
r-z runs by (p^n+1/2 + q) dV with the true volumes (area-weighted momentum, as the fixed
grid). Cell masses never change. Each cell holds one material (the scene's interfaces must lie on faces).

Boundaries: wall, symmetry and axis sides hold the normal velocity of their nodes at 0; an
outflow side is a free surface (zero pressure outside); a pressure side pushes with its
pressure. Inflow, void and particles are refused (they need the remap).
"""
from __future__ import annotations

import numpy as np

from . import _lagmesh, _lagrange
from .scene import Scene, SceneError, pressure

VF_PURE = 1e-12  # a cell is pure when one material's fraction is within this of 1


class MovingMesh:
    def __init__(self, scene: Scene, state):
        self.scene = scene
        g = state.geom
        I = g.interior
        ny, nx = g.ny, g.nx
        vf = np.stack([state.vf[m][I] for m in range(state.nmat)])
        self.mat = np.ascontiguousarray(np.argmax(vf, axis=0), dtype=np.int32)
        pure = np.take_along_axis(vf, self.mat[None], 0)[0] >= 1.0 - VF_PURE
        if not pure.all():
            raise SceneError(f"remap off: {int((~pure).sum())} cell(s) mixed at t = 0; a "
                             "Lagrangian mesh needs one material per cell (interfaces on cell "
                             "faces)")
        self.rz = not g.planar
        X, Y = np.meshgrid(g.xn[g.G:g.G + nx + 1], g.yn[g.G:g.G + ny + 1])
        self.X, self.Y = np.ascontiguousarray(X), np.ascontiguousarray(Y)
        N = g.interior_nodes
        self.ux = np.ascontiguousarray(state.ux[N])
        self.uy = np.ascontiguousarray(state.uy[N])
        self.rho = np.ascontiguousarray(state.rho[I])
        self.e = np.ascontiguousarray(state.e[I])
        self.eosp = np.array([m.eos.params() for m in scene.materials])
        self.A = np.zeros((ny, nx))
        self.V = np.zeros((ny, nx))
        _lagmesh.geometry(self.X, self.Y, self.A, self.V, self.rz)
        self.mass = self.rho * self.V
        self.p = np.zeros((ny, nx))
        self.cs = np.zeros((ny, nx))
        self.q = np.zeros((ny, nx))
        self.Fx = np.zeros((ny + 1, nx + 1))
        self.Fy = np.zeros((ny + 1, nx + 1))
        self.M = np.zeros((ny + 1, nx + 1))
        b = scene.boundaries
        # nodes whose x (y) velocity the sides hold at 0
        self.fix_x = np.zeros((ny + 1, nx + 1), bool)
        self.fix_y = np.zeros((ny + 1, nx + 1), bool)
        if b.left.reflective:
            self.fix_x[:, 0] = True
        if b.right.reflective:
            self.fix_x[:, -1] = True
        if b.bottom.reflective:
            self.fix_y[0, :] = True
        if b.top.reflective:
            self.fix_y[-1, :] = True
        self.p_ext = [s.pressure if s.kind == "pressure" else 0.0 for s in b.sides()]
        self.ux[self.fix_x] = 0.0
        self.uy[self.fix_y] = 0.0
        self.dt_control = None

    # ------------------------------------------------------------------ the step
    def stable_dt(self):
        """EOS, viscosity and the stable dt; dt_control: what limited it, (control, k, i) in
        the mesh's cells (see Solver.dt_control)."""
        num = self.scene.numerics
        prm = dict(q_quad=num.q_quad, q_lin=num.q_lin, cfl=self.scene.control.cfl,
                   dvol_max=num.dvol_max, viscosity=self.scene.effects.viscosity)
        dt, control, k, i = _lagmesh.eos_visc_dt(self.rho, self.e, self.mat, self.eosp, self.X,
                                                 self.Y, self.ux, self.uy, self.A, self.p,
                                                 self.cs, self.q, prm)
        self.dt_control = (_lagrange.DT_CONTROL_NAMES[control], k, i)
        return dt

    def _pressure(self, rho, e):
        p = np.empty_like(rho)
        for m, mat in enumerate(self.scene.materials):
            sel = self.mat == m
            p[sel] = pressure(mat.eos, rho[sel], e[sel])
        return p

    def _external(self, X, Y):
        """Forces of pressure sides on their boundary nodes: -p_ext x half of each edge's
        outward normal (length = the edge's) to each of its two nodes."""
        for side, pe in enumerate(self.p_ext):
            if pe == 0.0:
                continue
            if side == 0:    # left: nodes [:, 0] upwards; outward normal (dy, -dx) -> (-, )
                xs, ys, sl = X[:, 0], Y[:, 0], (slice(None), 0)
                sgn = -1.0
            elif side == 1:
                xs, ys, sl = X[:, -1], Y[:, -1], (slice(None), -1)
                sgn = 1.0
            elif side == 2:
                xs, ys, sl = X[0, :], Y[0, :], (0, slice(None))
                sgn = 1.0
            else:
                xs, ys, sl = X[-1, :], Y[-1, :], (-1, slice(None))
                sgn = -1.0
            dx, dy = np.diff(xs), np.diff(ys)
            # normal of the edge (dx, dy) turned clockwise: (dy, -dx); sgn makes it outward
            nx_, ny_ = sgn * dy, -sgn * dx
            fx = np.zeros(len(xs))
            fy = np.zeros(len(xs))
            fx[:-1] -= 0.5 * pe * nx_
            fx[1:] -= 0.5 * pe * nx_
            fy[:-1] -= 0.5 * pe * ny_
            fy[1:] -= 0.5 * pe * ny_
            self.Fx[sl] += fx
            self.Fy[sl] += fy

    def step(self, dt):
        """The four stages in order (the plan runs them one by one, mmpc/stages/lagrange.py)."""
        self.predict(dt)
        self.forces(dt)
        self.move(dt)
        self.energy(dt)

    def predict(self, dt):
        """Half a step with u^n: the predicted mesh and p at n + 1/2."""
        self.X0, self.Y0, self.V0 = self.X, self.Y, self.V.copy()
        self.ux0, self.uy0 = self.ux.copy(), self.uy.copy()
        self.Xh = self.X0 + 0.5 * dt * self.ux0
        self.Yh = self.Y0 + 0.5 * dt * self.uy0
        Ah = np.empty_like(self.A)
        Vh = np.empty_like(self.V)
        _lagmesh.geometry(self.Xh, self.Yh, Ah, Vh, self.rz)
        eh = self.e - (self.p + self.q) * (Vh - self.V0) / self.mass
        self.ph = self._pressure(self.mass / Vh, eh)

    def forces(self, dt):
        """Corner forces at the predicted mesh (hourglass viscosity on the velocities at n,
        kappa rho c sqrt(A) per cell), pressure sides, node masses at time n (area-weighted in
        r-z); the nodes accelerate."""
        self.hw = np.ascontiguousarray(self.scene.numerics.hourglass * self.rho * self.cs
                                       * np.sqrt(np.abs(self.A)))
        _lagmesh.corner_forces(self.Xh, self.Yh, self.ph, self.q, self.Fx, self.Fy, self.hw,
                               self.ux0, self.uy0)
        self._external(self.Xh, self.Yh)
        _lagmesh.node_mass(self.rho, self.A, self.M)
        self.mpl = self.rho * self.A  # planar cell masses at n (area-weighted momentum)
        self.ux = self.ux0 + dt * self.Fx / self.M
        self.uy = self.uy0 + dt * self.Fy / self.M
        self.ux[self.fix_x] = 0.0
        self.uy[self.fix_y] = 0.0

    def move(self, dt):
        """The mesh moves with the time-centred velocity."""
        self.X = self.X0 + 0.5 * dt * (self.ux0 + self.ux)
        self.Y = self.Y0 + 0.5 * dt * (self.uy0 + self.uy)
        _lagmesh.geometry(self.X, self.Y, self.A, self.V, self.rz)
        if (self.V <= 0.0).any():
            k, i = np.argwhere(self.V <= 0.0)[0]
            raise FloatingPointError(f"remap off: cell ({k}, {i}) turned inside out (the mesh "
                                     "tangled); a pure Lagrangian run cannot continue")

    def energy(self, dt):
        """Planar: the work of the corner forces (hourglass included); r-z: (p + q) dV and the
        hourglass work as heat, per planar mass (the forces are area-weighted)."""
        if self.rz:
            self.e = self.e - (self.ph + self.q) * (self.V - self.V0) / self.mass
            z = np.zeros_like(self.e)
            _lagmesh.compatible_energy(dt, self.Xh, self.Yh, z, z, self.ux0, self.uy0, self.ux,
                                       self.uy, self.mpl, self.e, self.hw)
        else:
            _lagmesh.compatible_energy(dt, self.Xh, self.Yh, self.ph, self.q, self.ux0,
                                       self.uy0, self.ux, self.uy, self.mass, self.e, self.hw)
        self.rho = self.mass / self.V

    # ------------------------------------------------------------------ the state
    def sync(self, state):
        """Copy the mesh's fields into the state's interior (outputs, checks, checkpoints)."""
        g = state.geom
        I, N = g.interior, g.interior_nodes
        # the state's totals (mass, energies) and the cases' analyses see the moved mesh
        g.vol[I] = self.V
        state.mesh_xy = (self.X, self.Y)
        state.rho[I] = self.rho
        state.e[I] = self.e
        state.ux[N] = self.ux
        state.uy[N] = self.uy
        if state.nmat > 1:
            for m in range(state.nmat):
                sel = self.mat == m
                state.vf[m][I] = sel
                state.rho_m[m][I] = np.where(sel, self.rho, 0.0)
                state.e_m[m][I] = np.where(sel, self.e, 0.0)

    def arrays(self):
        return {"_lag_X": self.X, "_lag_Y": self.Y, "_lag_mass": self.mass}

    def load(self, arrays, state):
        g = state.geom
        I, N = g.interior, g.interior_nodes
        self.X = np.ascontiguousarray(arrays["_lag_X"])
        self.Y = np.ascontiguousarray(arrays["_lag_Y"])
        self.mass = np.ascontiguousarray(arrays["_lag_mass"])
        self.rho = np.ascontiguousarray(state.rho[I])
        self.e = np.ascontiguousarray(state.e[I])
        self.ux = np.ascontiguousarray(state.ux[N])
        self.uy = np.ascontiguousarray(state.uy[N])
        _lagmesh.geometry(self.X, self.Y, self.A, self.V, self.rz)
