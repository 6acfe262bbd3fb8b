"""Particles only where they matter: the interface band (§6)."""
import pytest

from helpers import booked_mass_error, shared_run

ROUND = 1e-12


def band_run(name, **params):
    # particle_invariants after every step (the band's rules: all or nothing per cell)
    return shared_run(name, method="mpm", coverage="band", check="particles", **params)


@pytest.mark.parametrize("name,params", [
    ("cross", {}),
    ("blast", {"nx": 60, "ny": 60, "size": 6.0, "t_end": 40.0}),
    ("shell", {"nx": 55, "ny": 55}),
])
def test_all_or_nothing_and_conservation_over_whole_runs(name, params):
    # particle_invariants after every step: V_xi = sum V_p where the material is on particles,
    # none outside its band, none missing inside it, positive volumes, the cap
    r = band_run(name, **params)
    assert booked_mass_error(r.summary) <= ROUND
    assert all(m["particles"] in ("band", "none") for m in r.summary["materials"])


def test_band_keeps_cross_accuracy_and_monotone():
    a = shared_run("cross", method="mpm").summary
    b = band_run("cross").summary
    g = shared_run("cross", method="grid").summary
    print(f"cross L1(rho): all {a['errors']['L1_density']:.2e} band "
          f"{b['errors']['L1_density']:.4f} grid {g['errors']['L1_density']:.4f}; particles max "
          f"all {a['particles']['max']} band {b['particles']['max']}")
    # particles everywhere: the translation is exact (boxes cut at faces, round-off only); in
    # the band, cells join it part-filled from the grid form, which does not say where in the
    # cell the material is (their boxes start spread over the cell): an error of the cells
    # that join, a few per cent of them, so well under a tenth of the grid-only method's
    assert a["errors"]["L1_density"] <= 1e-12
    assert b["errors"]["L1_density"] <= 0.1 * g["errors"]["L1_density"]
    assert b["errors"]["density_min"] >= 1 - ROUND and b["errors"]["density_max"] <= 10 + 1e-11


BLAST = {"size": 4.0, "t_end": 40.0, "ppc": 1}


@pytest.mark.parametrize("name,sizes,extra,shrink", [
    # the hot sphere's surface is a line in a large area: the fraction about halves. From 20^2
    # on the band (3 cells each side) is a small part of the material (fraction 0.23 at 20^2,
    # 0.11 at 40^2 measured), so the coarse pair shows the line-against-area scaling as well;
    # the pair above it is -m slow
    ("blast", (20, 40), BLAST, 0.75),
    pytest.param("blast", (40, 80), BLAST, 0.75, marks=pytest.mark.slow),
    # the cross's arms are 8 cells wide at 60^2: a band of 3 cells each side is most of it,
    # so its fraction falls slower (0.74 -> 0.61 measured); it must still fall
    ("cross", (60, 120), {}, 0.9),
])
def test_band_count_scales_with_interface_length(name, sizes, extra, shrink):
    fr = []
    for n in sizes:
        a = shared_run(name, method="mpm", nx=n, ny=n, **extra)
        b = band_run(name, nx=n, ny=n, **extra)
        fr.append(b.summary["particles"]["max"] / a.summary["particles"]["max"])
        print(f"{name} {n}^2: max particles all {a.summary['particles']['max']}, band "
              f"{b.summary['particles']['max']} (fraction {fr[-1]:.3f})")
    # the band is a line, the material an area: the fraction shrinks under refinement
    assert fr[1] < shrink * fr[0]
