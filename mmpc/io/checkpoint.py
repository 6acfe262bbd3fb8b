"""Checkpoints: every array the next step reads, plus the scalars of the run, in one .npz; a run
of N > 1 ranks saves one such file per rank (its block, ghosts included) and a manifest that
names them (mmpc/io/folder.py reads both)."""
from __future__ import annotations

import hashlib
import json

import numpy as np

from .atomic import atomic_path


def save_checkpoint(path, arrays: dict, meta: dict):
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                     **arrays)


def load_checkpoint(path):
    with np.load(path) as z:
        meta = json.loads(bytes(z["__meta__"]).decode())
        arrays = {k: z[k].copy() for k in z.files if k != "__meta__"}
    return arrays, meta


def save_piece(path, arrays: dict, meta: dict) -> dict:
    """One rank's checkpoint piece (save_checkpoint's layout), atomically; returns what the
    manifest records of it: its size and sha256."""
    save_checkpoint(path, arrays, meta)
    return {"bytes": path.stat().st_size, "sha256": file_sha256(path)}


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
