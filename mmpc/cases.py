"""Cases: modules in cases/ (or any script) with PARAMS, scene(**params) and maybe analyse().

A case declares its parameters as `PARAMS = {"nx": Param(200, "cells along x", lo=1), ...}`;
`--set KEY=VALUE` is parsed by the declared type and range, and refused in one line otherwise.
"""
from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Tuple

from .scene import SceneError



def _cases_dir() -> Path:
    """The built-in case scripts: the checkout's cases/ folder, shipped in the package as
    mmpc.builtin (pyproject.toml)."""
    try:
        import importlib.resources
        return Path(str(importlib.resources.files("mmpc.builtin")))
    except (ImportError, TypeError):
        return Path(__file__).resolve().parent.parent / "cases"


CASES_DIR = _cases_dir()


@dataclass(frozen=True)
class Param:
    default: Any
    help: str = ""
    lo: Optional[float] = None
    hi: Optional[float] = None
    choices: Optional[Tuple] = None
    lo_open: bool = False

    def parse(self, key: str, text):
        """A value from the command line (str) or Python; raises SceneError in one line."""
        kind = type(self.default)
        if kind is bool:
            if isinstance(text, bool):
                v = text
            elif str(text).lower() in ("1", "true", "yes", "on"):
                v = True
            elif str(text).lower() in ("0", "false", "no", "off"):
                v = False
            else:
                raise SceneError(f"{key}: expected true or false, got {text!r}")
        elif kind is int:
            try:
                v = int(str(text), 10) if isinstance(text, str) else text
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ValueError
            except ValueError:
                raise SceneError(f"{key}: expected an integer, got {text!r}") from None
        elif kind is float:
            try:
                v = float(text)
                if isinstance(text, bool):
                    raise ValueError
            except (TypeError, ValueError):
                raise SceneError(f"{key}: expected a number, got {text!r}") from None
            if not math.isfinite(v):
                raise SceneError(f"{key}: must be finite, got {text!r}")
        else:
            v = str(text)
        if self.choices is not None and v not in self.choices:
            raise SceneError(f"{key}: got {text!r}, allowed one of "
                             f"{', '.join(map(str, self.choices))}")
        if kind in (int, float):
            lo_bad = self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo))
            hi_bad = self.hi is not None and v > self.hi
            if lo_bad or hi_bad:
                lo = "(-inf" if self.lo is None else ("(" if self.lo_open else "[") + f"{self.lo}"
                hi = "inf)" if self.hi is None else f"{self.hi}]"
                raise SceneError(f"{key}: got {text!r}, allowed {lo}, {hi}")
        return v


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
    if not isinstance(getattr(mod, "PARAMS", None), dict) or not all(
            isinstance(p, Param) for p in mod.PARAMS.values()):
        raise SceneError(f"case {path}: PARAMS must be a dict of mmpc.Param")
    if not callable(getattr(mod, "scene", None)):
        raise SceneError(f"case {path}: scene must be a function")
    mod.__mmpc_path__ = path
    return mod


def script_hash(path) -> str:
    """sha256 of a case script (a restart refuses a changed one)."""
    import hashlib
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def describe(mod) -> str:
    return (mod.__doc__ or "").strip().splitlines()[0] if mod.__doc__ else ""


# Keys every case takes (they change the scene's particles, not the case's own parameters).
GENERIC = {
    "history": Param("", "Lagrangian history variables on particles, a comma list of "
                         "peak_pressure, peak_density, burn_fraction, peak_cell_pressure, "
                         "origin_x, origin_y"),
    "burn_k": Param(1.0, "burn_fraction rate k", lo=0.0),
    "burn_pref": Param(1.0, "burn_fraction reference pressure", lo=0.0, lo_open=True),
    "burn_m": Param(1.0, "burn_fraction pressure exponent", lo=0.0, hi=10.0),
    "remap": Param(True, "the Eulerian remap (false: a pure Lagrangian run on a moving mesh)"),
}


def resolve_params(mod, overrides: dict) -> dict:
    """Defaults updated by overrides (strings or values), each parsed by its Param. The
    GENERIC keys are included only when given."""
    params = {k: p.default for k, p in mod.PARAMS.items()}
    for k, v in overrides.items():
        if k in GENERIC and k not in mod.PARAMS:
            params[k] = GENERIC[k].parse(k, v)
            continue
        if k not in mod.PARAMS:
            raise SceneError(f"--set {k}: unknown parameter, allowed one of "
                             f"{', '.join(list(mod.PARAMS) + list(GENERIC))}")
        params[k] = mod.PARAMS[k].parse(k, v)
    return params


def parse_sets(items) -> dict:
    out = {}
    for item in items or ():
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected KEY=VALUE")
        k, v = item.split("=", 1)
        k = k.strip()
        if not k:
            raise SceneError(f"--set {item!r}: empty key")
        out[k] = v.strip()
    return out


def build(mod, params: dict, method: Optional[str] = None, coverage: Optional[str] = None):
    """The case's scene with its resolved parameters recorded on it; `method` (grid, mpm, pic)
    overrides how the case's particle materials are treated."""
    import dataclasses
    generic = {k: params[k] for k in GENERIC if k in params and k not in mod.PARAMS}
    sc = _call_scene(mod, {k: v for k, v in params.items() if k not in generic})
    if method is None and sc.particles.materials:
        method = sc.particles.method  # the scene's own choice
    if method is not None:
        if method != "grid" and not sc.particles.materials:
            raise SceneError(f"--method {method}: case {sc.name!r} declares no particle "
                             "materials, allowed: grid")
        sc = dataclasses.replace(sc, particles=dataclasses.replace(sc.particles, method=method))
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
        po = sc.particles
        burn = tuple(generic.get(k, d) for k, d in zip(("burn_k", "burn_pref", "burn_m"),
                                                       po.burn))
        hist = generic.get("history")
        hist = po.history if hist is None else tuple(h.strip() for h in hist.split(",")
                                                     if h.strip())
        po = dataclasses.replace(po, history=hist, burn=burn)
        sc = dataclasses.replace(sc, particles=po)
    return dataclasses.replace(sc, params=dict(params))


def _call_scene(mod, kwargs):
    """mod.scene(**kwargs), with a scene() that does not take its PARAMS said in one line."""
    import inspect
    from .scene import Scene
    where = getattr(mod, "__mmpc_path__", mod.__name__)
    try:
        sig = inspect.signature(mod.scene)
        sig.bind(**kwargs)
    except TypeError as e:
        raise SceneError(f"case {where}: scene() does not match PARAMS ({e})") from None
    except ValueError:
        pass  # no signature to check (a builtin or C callable)
    try:
        sc = mod.scene(**kwargs)
    except SceneError:
        raise
    except Exception as e:
        raise SceneError(f"case {where}: scene() failed: {type(e).__name__}: {e}") from None
    if not isinstance(sc, Scene):
        raise SceneError(f"case {where}: scene() must return an mmpc.Scene, got "
                         f"{type(sc).__name__}")
    return sc


@dataclass(frozen=True)
class Case:
    """A case ready to run: its script, resolved parameters, scene and method."""
    name: str
    path: Path
    module: Any
    params: dict
    scene: Any
    method: str

    @property
    def builtin(self) -> bool:
        return self.path.parent == CASES_DIR.resolve()

    def analyse(self):
        return getattr(self.module, "analyse", None)

    def monitor(self):
        return self.module.monitor() if hasattr(self.module, "monitor") else None


METHODS = ("grid", "pic", "mpm")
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
    used = sc.particles.method if sc.particles.materials else "grid"
    return Case(mod.__mmpc_path__.stem, mod.__mmpc_path__, mod, params, sc, used)


def restart_case(meta: dict, t: float, overrides: Optional[dict] = None) -> Case:
    """The case a checkpoint records (its script by path and sha256, so a changed or another
    script of the same name is refused), with only t_end changeable, never below the
    checkpoint's time."""
    script = meta.get("script")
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
    used = sc.particles.method if sc.particles.materials else "grid"
    return Case(meta["case"], path, mod, params, sc, used)
