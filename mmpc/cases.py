"""Cases: a script (a built-in in cases/ or any path) that declares PARAMS, builds its scene in
scene(p) and may analyse() its result, loaded, resolved and built into a Case by prepare().

A case declares its parameters as `PARAMS = {"nx": Param(200, "cells along x", lo=1), ...}`
(mmpc.params); `--set KEY=VALUE` is parsed by the declared type and range, refused in one line
otherwise, and scene() receives the resolved values as one read-only object, `p.nx`.
"""
from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from .params import GENERIC, Param, Params, parse_sets, resolve  # noqa: F401 (mmpc.cases.Param)
from .scene import METHODS, SceneError, with_method  # noqa: F401 (mmpc.cases.METHODS)


def _cases_dir() -> Path:
    """The built-in case scripts: the checkout's cases/ folder, shipped in the package as
    mmpc.builtin (pyproject.toml). Found by its import spec, without importing it or
    importlib.resources (a fifth of the command's own import time)."""
    try:
        spec = importlib.util.find_spec("mmpc.builtin")
    except ImportError:
        spec = None
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    return Path(__file__).resolve().parent.parent / "cases"


CASES_DIR = _cases_dir()


def list_cases():
    return sorted(p.stem for p in CASES_DIR.glob("*.py") if not p.stem.startswith("_"))


def case_path(name_or_path) -> Path:
    """The script of a built-in case name or a path to a case script (README, "Case
    scripts"); one line if there is none."""
    if not isinstance(name_or_path, (str, Path)):
        raise SceneError(f"case: expected a case name or a path, got "
                         f"{type(name_or_path).__name__}")
    text = str(name_or_path)
    p = Path(text)
    if p.suffix == ".py" or "/" in text or p.is_file():
        if not p.is_file():
            raise SceneError(f"case: no such file {text}" if not p.exists() else
                             f"case: {text} is not a file")
        return p.resolve()
    path = CASES_DIR / f"{text}.py"
    if text.startswith("_") or not path.is_file():
        raise SceneError(f"case: unknown case {text!r}, allowed one of "
                         f"{', '.join(list_cases())} or a path to a case script")
    return path


def _check_source(path: Path):
    """Refuse a script that defines no PARAMS or scene() before running any of it."""
    import ast
    try:
        tree = ast.parse(path.read_bytes(), filename=str(path))
    except SyntaxError as e:
        raise SceneError(f"case {path}: syntax error at line {e.lineno}: {e.msg}") from None
    except (OSError, ValueError) as e:
        raise SceneError(f"case {path}: cannot read it ({e})") from None
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
    for attr in ("PARAMS", "scene"):
        if attr not in names:
            raise SceneError(f"case {path}: must define {attr} at module level "
                             f"(README, \"Case scripts\")")


def load_case(name_or_path):
    """The case module for a name in cases/ or a path to a script."""
    path = case_path(name_or_path)
    _check_source(path)
    spec = importlib.util.spec_from_file_location(f"mmpc_case_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except SceneError:
        raise
    except Exception as e:  # the user's script: say where, in one line
        raise SceneError(f"case {path}: loading it failed: {type(e).__name__}: {e}") from None
    except SystemExit as e:  # (not an Exception: it would end mmpc with the script's status)
        raise SceneError(f"case {path}: loading it called sys.exit({_code(e)}); a case "
                         "script defines PARAMS and scene(p) and does not exit") from None
    if not isinstance(getattr(mod, "PARAMS", None), dict) or not all(
            isinstance(p, Param) for p in mod.PARAMS.values()):
        raise SceneError(f"case {path}: PARAMS must be a dict of mmpc.Param")
    for k, prm in mod.PARAMS.items():  # a default its own range refuses is the script's error
        try:
            prm.parse(k, prm.default)
        except SceneError as e:
            raise SceneError(f"case {path}: the default of parameter {e}") from None
    if not callable(getattr(mod, "scene", None)):
        raise SceneError(f"case {path}: scene must be a function")
    mod.__mmpc_path__ = path
    return mod


def _code(e: SystemExit) -> str:
    """The argument sys.exit was given, as the script wrote it ('' for none)."""
    return "" if e.code is None else repr(e.code)


def script_hash(path) -> str:
    """sha256 of a case script (a restart refuses a changed one)."""
    import hashlib
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def describe(mod) -> str:
    """The docstring's first paragraph, on one line."""
    doc = (mod.__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split()) if doc else ""


def resolve_params(mod, overrides: dict) -> dict:
    """The case's PARAMS defaults updated by overrides (mmpc.params.resolve)."""
    return resolve(mod.PARAMS, overrides)


def build(mod, params: dict, method: Optional[str] = None, coverage: Optional[str] = None):
    """The case's scene with its resolved parameters recorded on it; `method` (grid, mpm, pic)
    overrides how the case's particle materials are treated."""
    import dataclasses
    generic = {k: params[k] for k in GENERIC if k in params and k not in mod.PARAMS}
    sc = _call_scene(mod, {k: v for k, v in params.items() if k not in generic})
    if method is not None:
        sc = with_method(sc, method)
    if coverage is not None:
        if not sc.particles.materials:
            raise SceneError(f"--particles {coverage}: case {sc.name!r} declares no particle "
                             "materials")
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles,
                                                                   coverage=coverage))
    if "remap" in generic:
        sc = dataclasses.replace(sc, effects=dataclasses.replace(sc.effects,
                                                                 remap=generic["remap"]))
    if generic:
        part = sc.particles
        burn = tuple(generic.get(k, d) for k, d in zip(("burn_k", "burn_pref", "burn_m"),
                                                       part.burn))
        hist = generic.get("history")
        hist = part.history if hist is None else tuple(h.strip() for h in hist.split(",")
                                                       if h.strip())
        sc = dataclasses.replace(sc, particles=dataclasses.replace(part, history=hist,
                                                                   burn=burn))
    return dataclasses.replace(sc, params=dict(params))


def _call_scene(mod, values: dict):
    """mod.scene(p) with the values as one Params, or mod.scene(**values) for a scene() in the
    keyword style (its arguments named as PARAMS: docs/decisions.md, "Case parameters declared
    once"); one that takes neither, fails or returns no Scene is one line naming the script."""
    import inspect
    from .scene import Scene
    path = getattr(mod, "__mmpc_path__", None)
    where = path or mod.__name__
    try:
        sig = inspect.signature(mod.scene)
    except (TypeError, ValueError):
        sig = None  # no signature to check (a builtin or C callable)
    need = [] if sig is None else [q for q in sig.parameters.values() if q.default is q.empty
                                   and q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)]
    if sig is None or (len(need) == 1 and need[0].name not in values):
        args, kwargs = (Params(path.stem if path else mod.__name__, values),), {}
    else:
        args, kwargs = (), values
    try:
        if sig is not None:
            sig.bind(*args, **kwargs)
    except TypeError as e:
        raise SceneError(f"case {where}: scene() does not match PARAMS: it takes the parameters "
                         f"as one argument, scene(p) ({e})") from None
    try:
        sc = mod.scene(*args, **kwargs)
    except SceneError:
        raise
    except Exception as e:
        raise SceneError(f"case {where}: scene() failed: {type(e).__name__}: {e}") from None
    except SystemExit as e:
        raise SceneError(f"case {where}: scene() called sys.exit({_code(e)}); it returns an "
                         "mmpc.Scene") from None
    if not isinstance(sc, Scene):
        raise SceneError(f"case {where}: scene() must return an mmpc.Scene, got "
                         f"{type(sc).__name__}")
    return sc


@dataclass(frozen=True)
class Case:
    """A case ready to run: its script, resolved parameters and scene."""
    name: str
    path: Path
    module: Any
    params: dict
    scene: Any

    @property
    def method(self) -> str:
        """The method that runs (Scene.method: the scene's own unless overridden)."""
        return self.scene.method

    @property
    def builtin(self) -> bool:
        return self.path.parent == CASES_DIR.resolve()

    def analyse(self):
        return getattr(self.module, "analyse", None)

    def monitor(self):
        return self.module.monitor() if hasattr(self.module, "monitor") else None


COVERAGES = ("all", "band")


def prepare(name_or_path, overrides: Optional[dict] = None, method: Optional[str] = None,
            coverage: Optional[str] = None) -> Case:
    """Load, resolve and build a case (the one sequence every caller uses)."""
    if method is not None and method not in METHODS:
        raise SceneError(f"method: got {method!r}, allowed one of {', '.join(METHODS)}")
    if coverage is not None and coverage not in COVERAGES:
        raise SceneError(f"particles: got {coverage!r}, allowed one of {', '.join(COVERAGES)}")
    mod = load_case(name_or_path)
    params = resolve_params(mod, overrides or {})
    sc = build(mod, params, method, coverage)
    return Case(mod.__mmpc_path__.stem, mod.__mmpc_path__, mod, params, sc)


def restart_case(meta: dict, t: float, overrides: Optional[dict] = None, where="") -> Case:
    """The case a checkpoint records (its script by path and sha256, so a changed or another
    script of the same name is refused), with only t_end changeable, never below the
    checkpoint's time. A run of a Python scene has no script: refused, saying how to continue
    it (where: the run folder)."""
    script = meta.get("script")
    # (a checkpoint written before the mark: no script, and no built-in of its case's name)
    if meta.get("python_scene") or (not script and meta["case"] not in list_cases()):
        raise SceneError(f"--restart: the run in {where} came from a Python scene, not a case "
                         f"script; continue it from Python: mmpc.run(scene, {str(where)!r}, "
                         f"restart=True)")
    if script:
        path = Path(script)
        if not path.is_file():
            raise SceneError(f"--restart: the run's case script {path} is gone")
        if script_hash(path) != meta.get("script_sha256"):
            raise SceneError(f"--restart: the case script {path} changed since the run "
                             f"started; rerun without --restart")
    else:  # a checkpoint that predates the stored script: the built-in of that name
        path = case_path(meta["case"])
    mod = load_case(path)
    params = dict(meta["params"])
    for k, v in (overrides or {}).items():
        if k != "t_end":
            raise SceneError(f"--set {k}: only t_end can change on a restart")
        if k not in mod.PARAMS:
            raise SceneError(f"--set {k}: case {meta['case']!r} has no such parameter")
        params[k] = mod.PARAMS[k].parse(k, v)
        if params[k] < t:
            raise SceneError(f"--set t_end: got {v}, allowed [{t!r}, inf) (the "
                             f"checkpoint's time)")
    sc = build(mod, params, meta["method"], meta.get("coverage"))
    return Case(meta["case"], path, mod, params, sc)
