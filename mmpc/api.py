"""mmpc.run_case: a built-in case or a case script run from Python, as `mmpc run` runs it."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Optional

from .scene import SceneError


def run_case(name_or_path, *, method: Optional[str] = None, particles: Optional[str] = None,
             out=None, overwrite: bool = False, max_steps: Optional[int] = None,
             progress: bool = False, check: bool = False,
             on_output: Optional[Callable] = None, **params):
    """Run a case (a name of `mmpc cases` or a path to a case script) and return its Result.

    method: grid, pic or mpm (default: the case's own); particles: all or band (default: the
    case's own); out: a run folder to write the files `mmpc run` writes (default: none; a
    folder holding another run's files is refused unless overwrite); max_steps: stop early,
    leaving a checkpoint; check: the invariants after every step; on_output(snapshot): called
    at the start and at every output time with .t, .fields() and .particles(): an in-memory
    series; params: the case's parameters (`mmpc cases --params NAME`), as values or strings.

    Bad arguments raise SceneError (a ValueError) or TypeError with a one-line message.
    """
    from . import cases
    from .budget import check_budget
    from .checks import particle_invariants
    from .io import folder
    from .runner import run
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"run_case: name_or_path must be a case name or a path, got "
                        f"{type(name_or_path).__name__}")
    for key, val, kinds in (("method", method, str), ("particles", particles, str),
                            ("out", out, (str, os.PathLike))):
        if val is not None and not isinstance(val, kinds):
            raise TypeError(f"run_case: {key} must be a string, got {type(val).__name__}")
    if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int)
                                  or max_steps < 1):
        raise SceneError(f"max_steps: got {max_steps!r}, allowed an integer in [1, inf)")
    if on_output is not None and not callable(on_output):
        raise TypeError(f"run_case: on_output must be callable, got {type(on_output).__name__}")
    case = cases.prepare(Path(name_or_path) if isinstance(name_or_path, os.PathLike)
                         else name_or_path, params, method, particles)
    if out is not None:
        out = folder.run_folder(out, overwrite=overwrite, dry=True)
    check_budget(case.scene, out)
    return run(case.scene, out, method=case.method, max_steps=max_steps, progress=progress,
               analyse=case.analyse(), case=case.name, monitor=case.monitor(),
               on_step=particle_invariants if check else None, on_output=on_output,
               overwrite=overwrite, script=case.path)
