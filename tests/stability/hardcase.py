"""The hard cases' shared machinery (tests/stability/test_hard_cases.py and
test_hard_cases_ppm.py): the invariants watched after every step and the run that records
them."""
import numpy as np

from helpers import run_case
from mmpc.checks import InvariantError, particle_invariants

MASS_TOL = 1e-12
# specific internal energy of an ideal gas: e >= -EPS_E x max(u^2, |e|). With Numerics.ke_floor
# (the default) the remap's kinetic-energy return never takes e below 0 (its second-order
# defect is not sign-definite; before the floor, cold gas went down to -6e-7 u^2 on Noh), PdV in
# expansion keeps e' = e (1 - (g - 1) dV/V) > 0 for dV/V <= dvol_max = 0.5 < 1/(g - 1), and
# the remap's limited face values lie between neighbours: only round-off is left
EPS_E = 1e-13
VF_PRESENT = 1e-12

REPORT = {}


class Watch:
    def __init__(self):
        self.mass0 = None
        self.rho_min = np.inf
        self.mass_err = 0.0
        self.pmax = 0
        self.emax = 0.0

    def __call__(self, h):
        particle_invariants(h)
        s, g = h.state, h.state.geom
        I = (slice(None),) + g.interior
        vf, rho, e = s.vf[I], s.rho_m[I], s.e_m[I]
        # a fraction below VF_PRESENT is the round-off remainder of a material that has left
        # the cell (its volume is < 1e-12 of the cell, often with no mass): not matter there
        matter = vf > VF_PRESENT
        gas = matter.copy()
        for m, mat in enumerate(h.scene.materials):
            kind = type(mat.eos).__name__
            if kind == "Void":
                matter[m] = False
            # e >= 0 holds for an ideal gas; the three-term EOS's e takes the work of its cold
            # (tensile, P < 0 below rho0) pressure and may go below 0 legitimately
            if kind != "IdealGas":
                gas[m] = False
        if matter.any():
            self.rho_min = min(self.rho_min, float(rho[matter].min()))
            if rho[matter].min() <= 0:
                raise InvariantError(f"step {s.step}: non-positive density in matter")
            self.emax = max(self.emax, float(np.abs(e[matter]).max()),
                            float((s.ux ** 2 + s.uy ** 2).max()))
            if gas.any() and e[gas].min() < -EPS_E * max(self.emax, 1e-300):
                raise InvariantError(f"step {s.step}: e = {e[gas].min():.3e} < -eps")
        masses = [s.material_mass(m) if s.nmat > 1 else s.mass() for m in range(s.nmat)]
        if self.mass0 is None:  # first call, after step 1: the initial mass is what is + what left
            self.mass0 = [m1 + h.mass_out_m[m].sum() for m, m1 in enumerate(masses)]
        for m, (m0, m1) in enumerate(zip(self.mass0, masses)):
            if m0 > 0:
                booked = m0 - h.mass_out_m[m].sum()
                self.mass_err = max(self.mass_err, abs(m1 - booked) / m0)
        if self.mass_err > MASS_TOL:
            raise InvariantError(f"step {s.step}: mass error {self.mass_err:.2e}")
        if h.part is not None:
            self.pmax = max(self.pmax, h.part.n)


def hard(case, method, coverage=None, **params):
    w = Watch()
    r = run_case(case, method=method, coverage=coverage, on_step=w, **params)
    key = f"{case} {params.get('geometry', params.get('problem', ''))}".strip()
    label = (method or "grid") + (f"-{coverage}" if coverage else "")
    REPORT[(key, label)] = (w.rho_min, w.mass_err, w.pmax)
    print(f"{key:28s} {label:9s} min rho {w.rho_min:.3e}  mass err {w.mass_err:.1e}  "
          f"max particles {w.pmax}")
    return r, w


PIC_NOISE = ("classical PIC's own failure: whole particles over- and under-fill the cells of the "
             "heavy gas, so the contact's pressure equilibrium breaks (velocity deviation 0.15, "
             "pressure 0.49 of the ambient at 40^2) -- the non-monotonicity MPM's splitting "
             "removes")


# The long versions (-m slow) of both modules: the hard cases at production resolution, to
# their end times.
LONG = [
    ("noh", None, None, dict(geometry="planar", nx=400, ny=2)),
    ("noh", None, None, dict(geometry="cylindrical", nx=120, ny=120)),
    ("noh", None, None, dict(geometry="axisymmetric", nx=120, ny=120)),
    ("blast", "grid", None, dict(nx=120, ny=120, size=4.0, t_end=40.0, ambient_energy=1e-12)),
    ("blast", "mpm", "all", dict(nx=120, ny=120, size=4.0, t_end=40.0, ambient_energy=1e-12)),
    ("blast", "mpm", "band", dict(nx=120, ny=120, size=4.0, t_end=40.0, ambient_energy=1e-12)),
    ("sod", None, None, dict(problem="toro123", nx=1000)),
    ("shell", "grid", None, dict(t_end=0.6)),
    ("shell", "mpm", "all", dict(t_end=0.6)),
    ("shell", "mpm", "band", dict(t_end=0.6)),
    ("square", "mpm", "all", dict(ratio=1e4, nx=120, ny=120)),
    ("square", "pic", "all", dict(ratio=1e4, nx=120, ny=120)),
]
LONG_IDS = [f"{c}-{m or 'grid'}-{v or ''}-{'-'.join(map(str, p.values()))}"
            for c, m, v, p in LONG]
