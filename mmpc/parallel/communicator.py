"""The processes of a run: MPI's (mpi4py, when the process was started by mpiexec) or this
process alone. MPI is entered only under a launcher (its environment: PMI_SIZE from MPICH's
hydra, OMPI_COMM_WORLD_SIZE from Open MPI), so a plain `mmpc run` never loads an MPI library;
it is the same code on a 1 x 1 decomposition."""
from __future__ import annotations

import os
import sys

from ..scene import SceneError

LAUNCHER_SIZE = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE")
LAUNCHER_RANK = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK")


class World:
    """comm: MPI.COMM_WORLD, or None for one process; rank, size."""

    def __init__(self, comm, rank, size):
        self.comm, self.rank, self.size = comm, rank, size

    @property
    def root(self) -> bool:
        return self.rank == 0


_world = None


def _env_int(names, default):
    for n in names:
        v = os.environ.get(n, "").strip()
        if v.isdigit():
            return int(v)
    return default


def launched() -> bool:
    """Started by an MPI launcher (mpiexec)."""
    return any(n in os.environ for n in LAUNCHER_SIZE)


def world() -> World:
    """The run's processes (made once per process). Under a launcher without mpi4py: refused
    (SceneError) when there is more than one process."""
    global _world
    if _world is None:
        if not launched():
            _world = World(None, 0, 1)
        else:
            try:
                from mpi4py import MPI
            except ImportError:
                n = _env_int(LAUNCHER_SIZE, 1)
                if n > 1:
                    raise SceneError(f"parallel run: {n} processes (mpiexec), but mpi4py is not "
                                     "installed: pip install '.[mpi]'") from None
                _world = World(None, 0, 1)
                return _world
            c = MPI.COMM_WORLD
            _world = World(c, c.Get_rank(), c.Get_size())
    return _world


def launcher_rank() -> int:
    """This process's rank as the launcher numbers it (before MPI is entered)."""
    return _env_int(LAUNCHER_RANK, 0)


def is_root() -> bool:
    return world().root


def quiet_others():
    """Ranks other than 0 write nothing to stdout and stderr (rank 0 says everything the run
    has to say; every rank makes the same decisions); an uncaught exception on one of them
    still reaches the terminal, naming its rank, and aborts every rank (none is left waiting
    for it)."""
    if not launched() or launcher_rank() == 0:
        return
    real = sys.__stderr__
    devnull = open(os.devnull, "w")
    sys.stdout = devnull
    sys.stderr = devnull

    def hook(kind, value, tb):
        import traceback
        real.write(f"mmpc: rank {launcher_rank()}: "
                   + "".join(traceback.format_exception(kind, value, tb)))
        real.flush()
        w = _world
        if w is not None and w.comm is not None:
            w.comm.Abort(1)
    sys.excepthook = hook


# ---------------------------------------------------------------- rank 0's folder checks
_checked = False


def wait_for_root():
    """Ranks > 0: wait for rank 0's checks of the run folder (lock, overwrite); its refusal
    (one line) is theirs too."""
    w = world()
    if w.comm is None:
        return
    msg = w.comm.bcast(None, root=0)
    if msg is not None:
        raise SceneError(msg)


def root_begin():
    """Rank 0: its folder checks start (root_ready or root_failed ends them)."""
    global _checked
    _checked = False


def root_ready():
    """Rank 0: the folder is the run's; the others go on."""
    global _checked
    w = world()
    if w.comm is not None and not _checked:
        _checked = True
        w.comm.bcast(None, root=0)


def root_failed(msg: str):
    """Rank 0: the folder was refused before root_ready; the others refuse it too."""
    global _checked
    w = world()
    if w.comm is not None and not _checked:
        _checked = True
        w.comm.bcast(msg, root=0)


def root_decides(fn):
    """fn() (a run folder's checks: its lock, its files) on rank 0 alone, its value or its
    refusal (SceneError, one line) every rank's: the other ranks must not look at a folder
    rank 0 may already hold (they would see its lock and refuse). With one process fn()."""
    w = world()
    if w.comm is None:
        return fn()
    if w.root:
        try:
            value = fn()
        except SceneError as e:
            w.comm.bcast((False, str(e)), root=0)
            raise
        w.comm.bcast((True, value), root=0)
        return value
    ok, value = w.comm.bcast(None, root=0)
    if not ok:
        raise SceneError(value)
    return value


def each(fn, comm=None):
    """fn() on every rank of comm (the world's by default), the values of every rank in rank
    order on every rank: each rank's own files written or read. An exception on any rank is
    raised on every rank, so that none goes on to wait for one that stopped: the rank's own;
    on the others the first failing rank's, as a SceneError (a refusal: its line, said by
    rank 0), an OSError (naming the rank: the disk) or a RuntimeError naming the rank.
    Collective (not in the step: the values are pickled)."""
    comm = comm if comm is not None else world().comm
    if comm is None:
        return [fn()]
    err = None
    try:
        mine = (True, fn())
    except Exception as e:
        err = e
        kind = "scene" if isinstance(e, SceneError) else "os" if isinstance(e, OSError) \
            else "other"
        text = (e.strerror or str(e)) if kind == "os" else str(e) if kind == "scene" else \
            f"{type(e).__name__}: {e}"
        mine = (False, (kind, getattr(e, "errno", None) or 0, text,
                        getattr(e, "filename", None)))
    every = comm.allgather(mine)
    if err is not None:
        raise err
    for r, (ok, v) in enumerate(every):
        if not ok:
            kind, code, text, name = v
            if kind == "scene":
                raise SceneError(text)
            if kind == "os":
                raise OSError(code, f"rank {r}: {text}", name)
            raise RuntimeError(f"rank {r}: {text}")
    return [v for _, v in every]
