"""What a run will need before it starts: memory (fields, particles) and disk (snapshots), each
refused in one line above what the machine has (README, "Limits")."""
from __future__ import annotations

import shutil
from pathlib import Path

from .scene import SceneError
from .geometry import ghosts

# Bytes per cell (with ghosts) of the state and the work arrays, per run and per material:
# measured peak resident memory of cross/blast (2 materials) and shell (3) at 300^2 is
# 280-380 B a cell on the grid; 8 B x (20 + 15 per material) bounds it from above.
CELL_BYTES, MATERIAL_CELL_BYTES = 8 * 20, 8 * 15
# Bytes per particle (store, sweep and merge work): the 300^2 shell holds 125k particles in
# ~50 MB beyond its grid (~400 B each).
PARTICLE_BYTES = 500
# Particles a run can reach per seeded particle: splitting across faces before merging
# (the seed problems' maximum over initial count is 1-4).
PARTICLE_GROWTH = 4


def estimate(scene) -> dict:
    """Bytes of memory and disk the run needs (an upper estimate)."""
    g = scene.grid
    nmat = len(scene.materials)
    G = ghosts(scene)
    cells = (g.nx + 2 * G) * (g.ny + 2 * G)
    grid = cells * (CELL_BYTES + MATERIAL_CELL_BYTES * nmat)
    spec = scene.particles
    particles = 0
    if spec.materials and spec.method != "grid":
        particles = PARTICLE_GROWTH * spec.ppc * g.nx * g.ny
    memory = grid + particles * PARTICLE_BYTES
    # a snapshot: cell arrays (3 + 2 per material) and the node velocity, in doubles, and
    # 12 point arrays a particle; one per output plus the initial one, and the checkpoint
    snap = 8 * (g.nx * g.ny * (3 + 2 * nmat) + 3 * (g.nx + 1) * (g.ny + 1)) + 96 * particles
    disk = (scene.control.outputs + 1) * snap + grid + particles * 150
    return {"memory": memory, "disk": disk, "particles": particles}


def available_memory() -> int:
    """MemAvailable of /proc/meminfo in bytes (None where unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _gib(b):
    return f"{b / 2**30:.3g} GiB" if b >= 2**28 else f"{b / 2**20:.3g} MiB"


def check_budget(scene, out=None):
    """Refuse, in one line, a run that needs more memory than is available or more disk than
    the run folder's file system has free."""
    need = estimate(scene)
    have = available_memory()
    g = scene.grid
    if have is not None and need["memory"] > have:
        raise SceneError(f"memory: the run needs about {_gib(need['memory'])} "
                         f"({g.nx} x {g.ny} cells"
                         + (f", ~{need['particles']} particles" if need["particles"] else "")
                         + f"), {_gib(have)} is available; use a coarser grid")
    if out is not None:
        p = Path(out).resolve()
        while not p.exists():
            p = p.parent
        free = shutil.disk_usage(p).free
        if need["disk"] > free:
            raise SceneError(f"disk: the run writes about {_gib(need['disk'])} "
                             f"({scene.control.outputs} outputs of {g.nx} x {g.ny} cells), "
                             f"{_gib(free)} is free under {p}; set fewer outputs")
    return need
