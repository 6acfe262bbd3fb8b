"""Invariants a run must keep after every step (`mmpc run --check`, and the tests' on_step).

Each check raises InvariantError with one line naming the step, the cell and the figure.
"""
from __future__ import annotations

import numpy as np

VF_SUM_TOL = 1e-12   # sum of volume fractions: round-off of the normalisation
VF_RANGE_TOL = 1e-15  # fractions are clipped to [0, 1] up to one ulp of 1
# each material's mass now plus what left through the sides is its mass at t = 0, to round-off:
# a step adds ~1e-16 of what moved per cell sum, so 1e-10 of the mass that was there or passed
# through holds for 1e6 steps, and a scheme that makes mass (PIC once made 0.7 %) fails at once
MASS_TOL = 1e-10


class InvariantError(FloatingPointError):
    pass


def invariants(solver):
    """Finite fields, non-negative densities, fractions in [0, 1] summing to 1, every
    material's mass kept (what is there plus what left is what was there at t = 0)."""
    s = solver.state
    g = s.geom
    I = g.interior
    for name in ("rho", "e", "ux", "uy", "rho_m", "e_m"):  # (material,) cell or node
        a = getattr(s, name)
        if not np.all(np.isfinite(a)):
            where = tuple(int(v) for v in np.argwhere(~np.isfinite(a))[0])
            raise InvariantError(f"step {s.step}: {name} not finite at {where}")
    if s.rho[I].min() < 0:
        raise InvariantError(f"step {s.step}: negative density {s.rho[I].min()}")
    vf = s.vf[(slice(None),) + I]
    tot = vf.sum(axis=0)
    err = np.abs(tot - 1.0).max()
    if err > VF_SUM_TOL:
        raise InvariantError(f"step {s.step}: volume fractions sum to 1 +- {err:.2e}")
    if vf.min() < 0 or vf.max() > 1 + VF_RANGE_TOL:
        raise InvariantError(f"step {s.step}: volume fraction out of [0, 1]: "
                             f"{vf.min():.3e} .. {vf.max():.17g}")
    if s.nmat > 1 and s.rho_m[(slice(None),) + I].min() < 0:
        raise InvariantError(f"step {s.step}: negative material density")
    b = s.books
    names = [m.name for m in solver.scene.materials]
    masses = s.material_masses()
    for m in range(s.nmat if s.step > 0 else 0):  # (before the first step nothing has moved)
        now = masses[m]
        through = b.mass0_m[m] + np.abs(b.mass_out_m[m]).sum()
        err = now + b.mass_out_m[m].sum() - b.mass0_m[m]
        if abs(err) > MASS_TOL * through:
            raise InvariantError(f"step {s.step}: material {names[m]}: mass {now:.17g} + "
                                 f"{b.mass_out_m[m].sum():.17g} out differs from its initial "
                                 f"{b.mass0_m[m]:.17g} by {err:.3e}")


PARTICLE_VOL_TOL = 1e-12  # V_xi = sum V_p per cell, relative to the cell volume: round-off


def particle_invariants(solver):
    """With particles: positive particle volumes, particles only in their band and every band
    cell of their material holding some, at most the cap per cell; under MPM also every cell
    and particle material all on particles (V_xi = sum V_p) or none of it (§6). Classical
    PIC has no such identity: a particle goes whole to the cell its centre is in, so a cell's
    particles can hold more or less than its material (docs/method.md, "Sweep")."""
    invariants(solver)
    P = solver.part
    if P is None:
        return
    s = solver.state
    g = s.geom
    n = P.n
    if n and P.vol[:n].min() <= 0:
        raise InvariantError(f"step {s.step}: particle volume {P.vol[:n].min():.3e} <= 0")
    I = g.interior
    mpm = solver.scene.particles.method == "mpm"
    for m in solver.pmats:
        sel = P.mat[:n] == m
        V = np.zeros(s.rho.shape)
        C = np.zeros(s.rho.shape, np.int64)
        np.add.at(V, (P.pk[:n][sel], P.pi[:n][sel]), P.vol[:n][sel])
        np.add.at(C, (P.pk[:n][sel], P.pi[:n][sel]), 1)
        Vc = s.vf[m] * g.vol
        on = ((solver.pband >> m) & 1).astype(bool)
        has = C > 0
        if mpm:
            bad = has[I] & (np.abs(V - Vc)[I] > PARTICLE_VOL_TOL * g.vol[I])
            if bad.any():
                k, i = np.argwhere(bad)[0]
                raise InvariantError(f"step {s.step}: material {m} cell ({k}, {i}): sum of "
                                     f"particle volumes {V[I][k, i]:.17g} != its volume "
                                     f"{Vc[I][k, i]:.17g}")
        if (has & ~on)[I].any():
            raise InvariantError(f"step {s.step}: material {m} on particles outside its band")
        if (on & (Vc > PARTICLE_VOL_TOL * g.vol) & ~has)[I].any():
            raise InvariantError(f"step {s.step}: material {m} in its band without particles")
        if C.max() > solver.scene.particles.nmax:
            raise InvariantError(f"step {s.step}: {C.max()} particles of material {m} in a cell, "
                                 f"cap {solver.scene.particles.nmax}")
