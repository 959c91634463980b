"""laservs from Python: run robustness campaigns of laser-steering visual servo laws and read
their reports as dicts and Arrow tables.

    import laservs
    report = laservs.run("configs/robustness.toml", trials=200, set={"sim.steps": 400})
    df = report.trials.to_pandas()
    print(report.verdict()["statement"])

The campaign runs in the Rust library (the same code as the `laservs` command, the same
results for the same config, seed and backend); docs/python.md describes every function.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Union


def _private_runtime_dir() -> None:
    """Points XDG_RUNTIME_DIR at a private directory where it is unset or not a directory.

    The Vulkan loader (lavapipe's too) otherwise prints "XDG_RUNTIME_DIR is invalid or not set"
    dozens of times. The command-line program sets it first thing in main; inside Python the
    environment belongs to the interpreter, so the package sets it here, at import, through
    os.environ, before the library opens any device.
    """
    current = os.environ.get("XDG_RUNTIME_DIR")
    if current and os.path.isdir(current):
        return
    uid = os.getuid() if hasattr(os, "getuid") else 0
    path = os.path.join(tempfile.gettempdir(), f"laservs-runtime-{uid}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.stat(path)
    except OSError:
        return
    if os.path.isdir(path) and (not hasattr(os, "getuid") or st.st_uid == uid):
        os.environ["XDG_RUNTIME_DIR"] = path


_private_runtime_dir()

from . import _native  # noqa: E402  (after the environment is set)

__all__ = [
    "ConfigError",
    "Report",
    "keys",
    "load",
    "replay",
    "run",
    "simulate",
]

ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


class ConfigError(ValueError):
    """A config the library refuses, located as the command line locates it.

    Attributes:
        key: the config key at fault (``camera[1].center``, ``sim.gain``), or None for an
            error of the whole document.
        line: the 1-based line of the key in the config text, or None.
        file: the config file, or None for a config given as text or a dict.
        reason: the message without its location.
    """

    def __init__(
        self,
        message: str,
        key: Optional[str] = None,
        line: Optional[int] = None,
        file: Optional[str] = None,
        reason: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.key = key
        self.line = line
        self.file = file
        self.reason = reason if reason is not None else message


class Report:
    """A report directory: ``summary.json``, the trial table, the page and the recordings."""

    def __init__(self, dir: Union[str, "os.PathLike[str]"]) -> None:
        self.dir: Path = Path(dir).resolve()
        self._summary: Optional[Dict[str, Any]] = None

    def __repr__(self) -> str:
        return f"laservs.Report({str(self.dir)!r})"

    @property
    def summary(self) -> Dict[str, Any]:
        """``summary.json`` as a dict, equal to ``json.load`` of the file."""
        if self._summary is None:
            with open(self.dir / "summary.json", encoding="utf-8") as f:
                self._summary = json.load(f)
        return self._summary

    @property
    def trials(self) -> "pyarrow.Table":  # noqa: F821
        """The trial table (one row per trial and law) as a ``pyarrow.Table``.

        ``report.trials.to_pandas()`` gives a DataFrame; ``polars.from_arrow(report.trials)``
        a polars one.
        """
        parquet = self.dir / "trials.parquet"
        if parquet.exists():
            import pyarrow.parquet

            return pyarrow.parquet.read_table(parquet)
        csv = self.dir / "trials.csv"
        if csv.exists():
            import pyarrow.csv

            return pyarrow.csv.read_csv(csv)
        raise FileNotFoundError(f"{self.dir}: no trials.parquet or trials.csv")

    def verdict(self, point: int = 0) -> Dict[str, Any]:
        """Point ``point``'s verdict: the laws ranked and grouped by the paired tests
        (``ranking``, ``statement``, ``tested``)."""
        points = self.summary["points"]
        if not 0 <= point < len(points):
            raise IndexError(f"point {point}: the campaign has {len(points)} points")
        verdict = points[point].get("verdict")
        if verdict is None:
            raise KeyError(f"point {point} has no verdict")
        return verdict


def _source(config: ConfigLike) -> "tuple[Optional[str], Optional[str], str]":
    """(path, text, directory) of a config: a path, TOML text, or a dict."""
    if isinstance(config, Mapping):
        return None, _native.toml_of_json(json.dumps(config)), os.getcwd()
    if isinstance(config, os.PathLike):
        return os.fspath(config), None, os.getcwd()
    if isinstance(config, str):
        # TOML text has a newline or a `=`; a path has neither in practice.
        if "\n" in config or "=" in config:
            return None, config, os.getcwd()
        return config, None, os.getcwd()
    raise TypeError(f"config: a path, TOML text or a dict, not {type(config).__name__}")


def _value(v: Any) -> str:
    """A Python value as the TOML text `--set KEY=VALUE` takes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"a value of type {type(v).__name__} has no TOML form")


def _edits(set: Optional[Mapping[str, Any]]) -> List[str]:
    return [f"{k}={_value(v)}" for k, v in (set or {}).items()]


def _progress(enabled: bool) -> Optional[Callable[[str, int, int], None]]:
    """tqdm's bar where tqdm is installed (tqdm.auto: a widget in a notebook that has
    ipywidgets, text otherwise), a plain line on stderr without tqdm; None without progress.
    Never the library's terminal bars, which would write escape codes into a notebook."""
    if not enabled:
        return None
    try:
        import warnings

        with warnings.catch_warnings():
            # Without ipywidgets tqdm.auto warns, then draws text: text is what is wanted.
            warnings.simplefilter("ignore")
            from tqdm.auto import tqdm
    except ImportError:
        tqdm = None
    state: Dict[str, Any] = {"bar": None, "phase": None, "line": -1}

    def trials(done: int, total: int) -> None:
        if tqdm is not None:
            if state["bar"] is None:
                state["bar"] = tqdm(total=total, unit="trial", desc="laservs")
            state["bar"].update(done - state["bar"].n)
        elif total and done * 10 // total != state["line"]:
            state["line"] = done * 10 // total
            print(f"laservs: {done}/{total} trials", file=sys.stderr, flush=True)

    def update(phase: str, done: int, total: int) -> None:
        # The first call after the trials still carries their count: the bar ends full.
        if done >= 0 and (phase == "trials" or state["phase"] == "trials"):
            trials(done, total)
        if phase != "trials":
            if state["bar"] is not None:
                state["bar"].close()
                state["bar"] = None
            if phase == "statistics" and state["phase"] != "statistics":
                print("laservs: statistics", file=sys.stderr, flush=True)
        state["phase"] = phase

    return update


def run(
    config: ConfigLike,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    backend: Optional[str] = None,
    progress: bool = True,
    resume: bool = False,
    force: bool = False,
) -> Report:
    """Runs a campaign and returns its report, as ``laservs run`` does.

    Args:
        config: a config file's path, TOML text, or a dict with the config's structure.
        trials: trials per law and sweep point (``--trials``).
        seed: the campaign's seed (``--seed``).
        set: registry keys to values, the command line's ``--set KEY=VALUE`` each
            (``{"perturb.camera_rotation_deg": {"uniform": [0, 2]}}``).
        out: the report directory (``--out``); the config's default otherwise.
        backend: ``"auto"``, ``"cpu"`` or ``"gpu"`` (``--backend``); the config's
            ``campaign.backend`` otherwise, itself ``"auto"`` unless set.
        progress: a tqdm bar (a plain line without tqdm).
        resume: continue the run the directory holds, killed or interrupted (``--resume``).
        force: replace a report of another campaign in the directory (``--force``).

    Raises:
        ConfigError: the config is refused; ``key``, ``line`` and ``file`` say where.
        KeyboardInterrupt: Ctrl-C stopped the campaign after the block in flight; the
            directory is left for ``resume=True``.
    """
    path, text, cwd = _source(config)
    options = {
        "trials": trials,
        "seed": seed,
        "out": None if out is None else os.fspath(out),
        "backend": backend,
        "resume": resume,
        "force": force,
    }
    update = _progress(progress)
    try:
        dir = _native.run(path, text, cwd, _edits(set), options, update)
    finally:
        if update is not None:
            update("done", -1, -1)
    return Report(dir)


def load(dir: Union[str, "os.PathLike[str]"]) -> Report:
    """The report in ``dir``, checked: an error says what the directory lacks."""
    _native.read_summary(os.fspath(dir))
    return Report(dir)


def simulate(config: ConfigLike, *, seed: int = 0, backend: str = "cpu") -> Dict[str, Any]:
    """Each law once on the configured scenario, without perturbation (``laservs simulate
    --json``): ``{"backend": ..., "controllers": {law: {"metrics": ..., "trajectory": [...]}}}``.
    """
    path, text, cwd = _source(config)
    return json.loads(_native.simulate(path, text, cwd, seed, backend))


def replay(
    dir: Union[str, "os.PathLike[str]"],
    trial: int,
    controller: str,
    *,
    point: int = 0,
    seed: Optional[int] = None,
    backend: Optional[str] = None,
) -> Dict[str, Any]:
    """Trial ``trial`` of point ``point`` of the report in ``dir`` (or of a config file) with
    ``controller``, step by step (``laservs replay --json``): the scenario, the draws, the
    metrics and the trajectory. ``seed`` and ``backend`` default to the campaign's."""
    path = Path(dir)
    config = path / "config.toml" if path.is_dir() else path
    return json.loads(_native.replay(os.fspath(config), point, trial, controller, seed, backend))


def keys() -> List[Dict[str, Any]]:
    """The registry of numeric keys a distribution or a sweep may set: ``name``, ``label``,
    ``unit``, ``direction``, ``domain`` (in words, with ``low``/``high`` and whether each is
    included, ``integer``), ``per_camera`` and ``meaning``."""
    return json.loads(_native.keys())
