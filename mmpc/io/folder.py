"""Run folders (README, "Files"): one run writes into a folder at a time (a lock), a folder
holding another run's files is refused unless it is to be overwritten, and every path problem
is one line (a SceneError) before anything is written. The folder's checkpoint: one process's
checkpoint.npz, or a parallel run's manifest checkpoint.json and the pieces it names."""
from __future__ import annotations

import errno
import fcntl
import json
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..scene import SceneError

LOCK = ".mmpc.lock"
CHECKPOINT = "checkpoint.npz"
# a run of N > 1 ranks: the manifest of its checkpoint, which names one piece per rank
MANIFEST = "checkpoint.json"
PIECES = "checkpoint_*_*.npz"
# the files a run writes (the lock file excepted): --overwrite removes exactly these (and the
# grid_NNNN/ folders of a parallel run's snapshot pieces, left empty)
RUN_FILES = ("run.pvd", "summary.json", CHECKPOINT, MANIFEST, PIECES, "grid_*.vtr",
             "grid_*.pvtr", "grid_*/piece_*.vtr", "grid_*.vts", "particles_*.vtp", ".*.tmp*",
             "grid_*/.*.tmp*")


def piece_name(step: int, rank: int) -> str:
    """The file of one rank's checkpoint piece at a step (the manifest names it)."""
    return f"checkpoint_{step:08d}_{rank}.npz"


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
        if not (out / CHECKPOINT).is_file() and not (out / MANIFEST).is_file():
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
    for d in Path(out).glob("grid_*"):  # a parallel run's piece folders, now empty
        if d.is_dir():
            try:
                d.rmdir()
            except OSError:
                pass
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


# ------------------------------------------------------------------ a parallel run's checkpoint
def checkpoint_kind(out):
    """Which checkpoint a run folder holds: CHECKPOINT (one process's, the whole grid),
    MANIFEST (N ranks' pieces), or None. Each kind removes the other once it is in place; a
    run killed in between leaves both, and the newer (the larger step) is the run's."""
    out = Path(out)
    npz, man = (out / CHECKPOINT).is_file(), (out / MANIFEST).is_file()
    if not (npz and man):
        return CHECKPOINT if npz else MANIFEST if man else None
    steps = {}
    for kind, step in ((CHECKPOINT, _npz_step), (MANIFEST, _manifest_step)):
        try:
            steps[kind] = int(step(out / kind))
        except Exception:  # damaged: the other is the run's
            pass
    return MANIFEST if steps.get(MANIFEST, -1) > steps.get(CHECKPOINT, -1) else CHECKPOINT


def _npz_step(path):
    with np.load(path) as z:  # the metadata alone is read
        return json.loads(bytes(z["__meta__"]).decode())["step"]


def _manifest_step(path):
    return json.loads(Path(path).read_text())["step"]


MANIFEST_KEYS = ("step", "t", "ranks", "layout", "pieces", "case", "params", "entries")


def read_manifest(out) -> dict:
    """The manifest of a parallel run's checkpoint (its metadata, as a one-process checkpoint
    holds it, and its pieces), or one line saying it is damaged."""
    path = Path(out) / MANIFEST
    try:
        man = json.loads(path.read_text())
        for key in MANIFEST_KEYS:
            man[key]
        for piece in man["pieces"]:
            piece["file"], piece["bytes"], piece["sha256"], piece["rank"]
        if len(man["pieces"]) != man["ranks"]:
            raise ValueError(f"{len(man['pieces'])} pieces for {man['ranks']} ranks")
    except Exception as e:
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise SceneError(f"{path} is damaged ({why}); rerun without --restart") from None
    return man


def read_piece(out, man: dict, rank: int):
    """Rank `rank`'s piece of the checkpoint a manifest names: its arrays, after its size and
    sha256 are the manifest's (a missing, truncated or replaced piece is one line)."""
    from .checkpoint import file_sha256, load_checkpoint
    entry = man["pieces"][rank]
    path = Path(out) / entry["file"]
    try:
        if not path.is_file():
            raise FileNotFoundError("missing")
        size = path.stat().st_size
        if size != entry["bytes"]:
            raise ValueError(f"{size} bytes, the manifest says {entry['bytes']}")
        if file_sha256(path) != entry["sha256"]:
            raise ValueError("its sha256 is not the manifest's")
        arrays, meta = load_checkpoint(path)
        if meta.get("rank") != rank or meta.get("step") != man["step"]:
            raise ValueError(f"it holds rank {meta.get('rank')}, step {meta.get('step')}")
    except Exception as e:
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise SceneError(f"the checkpoint piece {path} of rank {rank} is damaged ({why}); "
                         f"rerun without --restart") from None
    return arrays


def write_manifest(out, man: dict):
    """The manifest, atomically, once every piece it names is complete; then the files of the
    checkpoint it replaces: the pieces it does not name, a one-process checkpoint."""
    from .atomic import write_json
    out = Path(out)
    write_json(out / MANIFEST, man)
    keep = {p["file"] for p in man["pieces"]}
    for p in out.glob(PIECES):
        if p.name not in keep:
            p.unlink(missing_ok=True)
    (out / CHECKPOINT).unlink(missing_ok=True)


def drop_manifest(out):
    """A one-process checkpoint is in place: an earlier parallel stint's manifest goes, then
    its pieces."""
    out = Path(out)
    if (out / MANIFEST).exists() or next(out.glob(PIECES), None) is not None:
        (out / MANIFEST).unlink(missing_ok=True)
        for p in out.glob(PIECES):
            p.unlink(missing_ok=True)


def read_meta(out):
    """(t, metadata) of a run folder's checkpoint, either kind, or one line saying it is
    damaged."""
    if checkpoint_kind(out) == MANIFEST:
        man = read_manifest(out)
        return float(man["t"]), man
    ck = Path(out) / CHECKPOINT
    try:
        with np.load(ck) as z:  # the metadata and t alone are read
            meta = json.loads(bytes(z["__meta__"]).decode())
            t = float(z["_t"])
        for key in ("step", "case", "params", "entries"):
            meta[key]
    except Exception as e:
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise SceneError(f"{ck} is damaged ({why}); rerun without --restart") from None
    return t, meta


def checkpoint_time(out):
    """The time a run folder's checkpoint holds, or None (none, or damaged)."""
    try:
        return read_meta(out)[0]
    except Exception:
        return None
