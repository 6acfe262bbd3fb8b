"""Run folders (README, "Files"): one run writes into a folder at a time (a lock), a folder
holding another run's files is refused unless it is to be overwritten, and every path problem
is one line (a SceneError) before anything is written."""
from __future__ import annotations

import errno
import fcntl
import os
from contextlib import contextmanager
from pathlib import Path

from ..scene import SceneError

LOCK = ".mmpc.lock"
CHECKPOINT = "checkpoint.npz"
# the files a run writes (the lock file excepted): --overwrite removes exactly these
RUN_FILES = ("run.pvd", "summary.json", CHECKPOINT, "grid_*.vtr", "grid_*.vts",
             "particles_*.vtp", ".*.tmp*")


# what `mmpc render` and `mmpc export` write into a run folder by default (its PNGs, export/):
# the previous run's pictures and exports go with it on --overwrite
EXPORT = "export"
POST_FILES = ("*.png", f"{EXPORT}/grid.xdmf", f"{EXPORT}/grid.h5", f"{EXPORT}/*.vtu",
              f"{EXPORT}/*.pvd", f"{EXPORT}/.*.tmp*")


def run_files(out: Path, patterns=RUN_FILES):
    return sorted({p for pat in patterns for p in Path(out).glob(pat) if p.is_file()})


def run_folder(out, *, overwrite: bool = False, restart: bool = False,
               dry: bool = False) -> Path:
    """Check `out` as a run folder and return it: for a restart it must hold a checkpoint;
    for a new run it must be creatable and writable, and not hold another run's files unless
    `overwrite`. `dry` (--explain): check, create nothing."""
    flag = "--restart" if restart else "--out"
    text = str(out)
    if not text.strip():
        raise SceneError(f"{flag}: empty path")
    out = Path(text)
    for parent in reversed(out.parents):  # a component that is a file
        if parent.exists() and not parent.is_dir():
            raise SceneError(f"{flag}: {out} is under {parent}, which is a file")
    if out.exists() and not out.is_dir():
        raise SceneError(f"{flag}: {out} is a file, not a folder")
    if out.is_dir():  # a run writing into it: named first, whatever it has written so far
        _refuse_if_locked(out, flag)
    if restart:
        if not out.is_dir():
            raise SceneError(f"{flag}: no such run folder {out}")
        if not (out / CHECKPOINT).is_file():
            raise SceneError(f"{flag}: no checkpoint in {out}")
        _writable(out, flag)
        return out
    if out.is_dir() and not overwrite:
        held = run_files(out)
        if held:
            names = ", ".join(p.name for p in held[:3]) + (", ..." if len(held) > 3 else "")
            raise SceneError(f"{flag}: {out} holds another run's files ({names}); give "
                             f"--overwrite to clear them, or another --out")
    if dry:  # nothing made: can it be? (before the disk estimate reads the free space there)
        _creatable(out, flag)
        return out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SceneError(f"{flag}: cannot create {out} ({e.strerror})") from None
    _writable(out, flag)
    return out


def _creatable(out: Path, flag: str):
    """The folder exists and takes files, or can be made: tried in its nearest existing
    ancestor with a probe folder made and removed."""
    if out.is_dir():
        _writable(out, flag)
        return
    base = next((a for a in out.absolute().parents if a.exists()), None)
    probe = (base or Path("/")) / f".mmpc.probe{os.getpid()}"
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as e:
        raise SceneError(f"{flag}: cannot create {out}: {base} does not take new folders "
                         f"({e.strerror})") from None


def _writable(out: Path, flag: str):
    probe = out / f".mmpc.probe{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise SceneError(f"{flag}: cannot write into {out} ({e.strerror})") from None


def clear_run_files(out):
    """Remove the previous run's files and what was made from them (POST_FILES); an export/
    left empty goes too (one holding anything else is kept)."""
    for p in run_files(out, RUN_FILES + POST_FILES):
        p.unlink()
    try:
        (Path(out) / EXPORT).rmdir()
    except OSError:
        pass


def _busy(out, flag, fd):
    pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
    return SceneError(f"{flag}: another run (pid {pid}) is writing into {out}; wait for it or "
                      f"choose another --out")


def _refuse_if_locked(out: Path, flag: str):
    """Refuse a folder whose lock another process holds (naming its pid); a lock file nobody
    holds (a run that ended) is free."""
    try:
        fd = os.open(Path(out) / LOCK, os.O_RDONLY)
    except OSError:
        return  # no lock file (or unreadable: the lock itself says so later)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _busy(out, flag, fd) from None
            raise
        fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


@contextmanager
def lock(out):
    """Hold the folder's lock for the run (released when the process ends, even killed);
    a second run into the folder is refused, naming the holder's pid."""
    path = Path(out) / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            raise _busy(out, "--out", fd) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def read_checkpoint(out):
    """The checkpoint of a run folder, or one line saying it is damaged."""
    from .checkpoint import load_checkpoint
    ck = Path(out) / CHECKPOINT
    try:
        arrays, meta = load_checkpoint(ck)
        for key in ("_t", "_dt_prev"):
            arrays[key]
        for key in ("step", "case", "params", "entries"):
            meta[key]
    except Exception as e:  # truncated, corrupted, empty, or not a checkpoint at all
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise SceneError(f"{ck} is damaged ({why}); rerun without --restart") from None
    return arrays, meta
