"""The Python API: load a scene, change it, run it, read the result.

::

    import fenics_kl

    scene = fenics_kl.load("scenes/cap-lambda5.toml")       # or fenics_kl.load({...})
    thin = scene.with_values({"material.thickness": 1e-3})  # a new validated scene
    result = fenics_kl.run(thin)                             # nothing written
    result.path["load"], result.critical_points, result.displacement

``run`` without ``out`` keeps everything in memory and writes nothing; with ``out`` it
writes the same folder as ``fenics-kl run SCENE --out DIR`` (the CLI is a thin layer over
this module) and holds the folder's lock while it runs. Collective under MPI: every rank
calls it with the same arguments, and every rank gets the same summary and path arrays (the
displacement is each rank's part of the distributed function).

Messages go to the ``fenics_kl`` logger (``logging.getLogger("fenics_kl")``; set its level
to INFO to see progress); a run with a folder also writes them to ``DIR/run.log``.
"""

from __future__ import annotations

import logging
import tomllib
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_kl.output.report import ReportError
from fenics_kl.scene import Scene, SceneError, load_scene, parse_scene

#: the scene ``fenics-kl run`` computes when given none
DEFAULT_SCENE = "default.toml"


def load(source: str | Path | Mapping | None = None,
         values: Mapping[str, Any] | None = None) -> Scene:
    """A validated scene from a TOML file, a dict (as TOML would give it), or None for the
    embedded default scene; ``values`` (key path -> value) are set on it as
    :meth:`Scene.with_values` does. Bad input raises :class:`SceneError` (one line)."""
    if source is None:
        text = resources.files("fenics_kl").joinpath("data", DEFAULT_SCENE).read_text()
        scene = parse_scene(tomllib.loads(text), f"<embedded {DEFAULT_SCENE}>")
    elif isinstance(source, Mapping):
        scene = parse_scene(dict(source), "<scene dict>")
    else:
        scene = load_scene(source)
    return scene.with_values(values) if values else scene


@dataclass
class Point:
    """One converged state, as the callback of :func:`run` sees it."""

    #: its path.csv row: ``step``, ``load``, the probes by name, frequencies, ...
    values: dict[str, float]
    #: the model's displacement (a dolfinx Function) at this state; it changes with the next
    #: state: copy it (``u.copy()``) to keep it
    u: Any

    @property
    def step(self) -> int:
        return int(self.values["step"])

    @property
    def load(self) -> float:
        return self.values["load"]


@dataclass
class Result:
    """What a run gives back."""

    #: what ``summary.json`` holds
    summary: dict
    #: path.csv as arrays: one numpy array per column (``step``, ``load``, probes, ...)
    path: dict[str, np.ndarray]
    #: the located critical points (limit points and bifurcations, with the harmonic check's
    #: bifurcations), in path order; each a dict as ``summary.json`` lists them
    critical_points: list[dict]
    #: the displacement at the last recorded state (a dolfinx Function; None for a resume
    #: that had nothing to do)
    displacement: Any = None
    #: the output folder (None: nothing was written)
    out: Path | None = None
    #: set when a resume found the run complete: why (nothing was computed or changed)
    nothing_to_do: str | None = None
    #: the path.csv rows as dicts
    rows: list[dict[str, float]] = field(default_factory=list, repr=False)

    @property
    def converged(self) -> bool:
        return bool(self.summary.get("converged"))

    def report(self, out: str | Path | None = None) -> Path:
        """Write the one-page report of this run's folder (:func:`report`)."""
        if self.out is None:
            raise ValueError("this run wrote no folder (run it with out=DIR) to report on")
        return report(self.out, out)


def run(scene: Scene | str | Path | Mapping, out: str | Path | None = None, *,
        resume: bool = False, overwrite: bool = False,
        on_point: Callable[[Point], None] | None = None,
        comm: MPI.Comm = MPI.COMM_WORLD) -> Result:
    """Compute ``scene`` (a :class:`Scene`, or what :func:`load` takes).

    ``out`` None: nothing is written anywhere. Otherwise the folder is checked and locked
    first (:func:`fenics_kl.analyses.claim_output`: a folder in use or holding results is
    refused with :class:`FolderError` and left unchanged; ``overwrite`` replaces results;
    ``resume`` continues the path run saved there). ``on_point(point)`` is called at every
    converged (recorded) state. Raises :class:`SceneError` for bad input,
    :class:`AnalysisError` when a solve cannot go on; a run that does not converge returns
    with ``summary["converged"]`` false and its completed states.
    """
    from fenics_kl.analyses import claim_output, compute

    if not isinstance(scene, Scene):
        scene = load(scene)
    if resume and out is None:
        raise ValueError("resume=True needs out, the folder of the run it continues")
    callback = None
    if on_point is not None:
        def callback(row: dict, u) -> None:
            on_point(Point(row, u))

    if out is None:
        with _run_log(None, comm, append=False):
            return _result(compute(scene, None, comm, on_point=callback), None)
    out = Path(out)
    folder = claim_output(scene, out, comm, resume=resume, overwrite=overwrite)
    try:
        if folder.nothing_to_do is not None:
            return _from_folder(out, folder.previous or {}, folder.nothing_to_do, comm)
        with _run_log(out, comm, append=resume):
            finished = compute(scene, out, comm, resume, on_point=callback)
    finally:
        folder.release()
    return _result(finished, out)


class _Forward(logging.Handler):
    """Passes the records of at least ``level`` on to ``parent``'s handlers (propagation
    as the logger had it before :func:`_run_log` lowered its level)."""

    def __init__(self, level: int, parent: logging.Logger):
        super().__init__(level)
        self.parent = parent

    def emit(self, record: logging.LogRecord) -> None:
        self.parent.handle(record)


@contextmanager
def _run_log(out: Path | None, comm: MPI.Comm, append: bool):
    """For the time of a run: messages from rank 0 only (every rank logs the same), and
    ``out/run.log`` on rank 0 with every message of the ``fenics_kl`` logger (DEBUG and up,
    as the CLI writes it); what reaches the logger's own handlers and its parents' (a
    notebook's, a script's ``logging.basicConfig``) is what their level let through before."""
    logger = logging.getLogger("fenics_kl")
    if comm.rank != 0:
        disabled, logger.disabled = logger.disabled, True
        try:
            yield
        finally:
            logger.disabled = disabled
        return
    if out is None:
        yield
        return
    level, propagate, effective = logger.level, logger.propagate, logger.getEffectiveLevel()
    out.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(out / "run.log", mode="a" if append else "w")
    handler.setLevel(logging.DEBUG)
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    added = [handler]
    if effective > logging.DEBUG:
        logger.setLevel(logging.DEBUG)
        for existing in logger.handlers:  # their threshold stays the logger's old one
            existing.addFilter(_AtLeast(effective))
        if propagate and logger.parent is not None:
            logger.propagate = False
            added.append(_Forward(effective, logger.parent))
    previous_handlers = list(logger.handlers)
    for new in added:
        logger.addHandler(new)
    try:
        yield
    finally:
        for new in added:
            logger.removeHandler(new)
        handler.close()
        for existing in previous_handlers:
            for f in [f for f in existing.filters if isinstance(f, _AtLeast)]:
                existing.removeFilter(f)
        logger.setLevel(level)
        logger.propagate = propagate


class _AtLeast(logging.Filter):
    """Records of at least ``level``."""

    def __init__(self, level: int):
        super().__init__()
        self.level = level

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= self.level


def report(folder: str | Path, out: str | Path | None = None, *,
           comm: MPI.Comm = MPI.COMM_WORLD) -> Path:
    """Write the one-page markdown report of a results folder (``out``, default
    ``folder/report.md``: the pictures, status, time, DOFs, a critical-point table and the
    scene's references against the computed values) from the files the run wrote; returns
    its path. Raises :class:`ReportError` (one line naming the path) for a folder that is
    not a run's results, or an ``out`` that is not a report it wrote (left untouched).
    Collective under MPI: rank 0 writes, every rank gets the path or the error."""
    from fenics_kl.output.report import write_report

    written, error = None, None
    if comm.rank == 0:
        try:
            written = write_report(folder, out)
        except ReportError as failure:
            error = str(failure)
    written, error = comm.bcast((written, error), root=0)
    if error is not None:
        raise ReportError(error)
    return written


def columns(rows: list[dict[str, float]], names: list[str] | None = None) -> dict[str, np.ndarray]:
    """Rows (dicts) as one numpy array per column (NaN where a row lacks the column)."""
    names = names if names is not None else list(dict.fromkeys(k for r in rows for k in r))
    return {name: np.array([float(r.get(name, np.nan)) for r in rows]) for name in names}


def critical_points(summary: dict) -> list[dict]:
    """The located critical points of a summary in path order: ``limit_points`` (limit points
    and bifurcations of the tangent) and the harmonic check's bifurcations (``kind``
    ``"bifurcation (harmonic check)"``); a surface model's bifurcations, which the summary
    lists in both, once."""
    points = [dict(p) for p in summary.get("limit_points", [])]
    if summary.get("model") == "axisymmetric":
        points += [{"kind": "bifurcation (harmonic check)", **b}
                   for b in summary.get("bifurcations", [])]
    return sorted(points, key=lambda p: (p["step"], p["load"]))


def _result(finished, out: Path | None) -> Result:
    rows = [dict(r) for r in finished.writer.rows]  # the same on every rank
    summary = finished.summary
    return Result(summary=summary, path=columns(rows, finished.writer.columns),
                  critical_points=critical_points(summary), displacement=finished.displacement(),
                  out=out, rows=rows)


def _from_folder(out: Path, summary: dict, why: str, comm: MPI.Comm) -> Result:
    """The result a complete run left in ``out`` (a resume with nothing to do)."""
    from fenics_kl.output.results import read_rows

    rows = comm.bcast(read_rows(out / "path.csv") if comm.rank == 0 else None, root=0)
    return Result(summary=summary, path=columns(rows), critical_points=critical_points(summary),
                  out=out, nothing_to_do=why, rows=rows)


__all__ = ["Point", "ReportError", "Result", "Scene", "SceneError", "load", "report", "run"]
