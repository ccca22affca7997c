"""Path state on disk, saved at every checkpoint of a path run (its first point, every critical
point, then once a second: :class:`fenics_kl.analyses.Checkpoints`), so ``--resume DIR``
continues a killed or interrupted run from there to the same path.

Each rank writes its owned part of the state and tangent vectors
(``DIR/state/rank-R-of-N.npz``, written atomically), so a run resumes on the same number of
ranks. The scalars (step, load, arclength, tangent load component, next step length) and the
hash of the scene are stored with them.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from mpi4py import MPI


class ResumeError(RuntimeError):
    """The folder holds no resumable state for this scene and rank count."""


def scene_hash(raw: dict) -> str:
    return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()


def _path(directory: Path, comm: MPI.Comm) -> Path:
    return Path(directory) / "state" / f"rank-{comm.rank}-of-{comm.size}.npz"


def save_path_state(directory: Path, comm: MPI.Comm, point, negative: int | None,
                    scene_key: str) -> None:
    """Write the state of one converged path point (collective, one file per rank)."""
    target = _path(directory, comm)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.stem + ".partial.npz")
    t_u, t_load = point.tangent
    scalars = {"step": point.step, "load": point.load, "arclength": point.arclength,
               "t_load": t_load, "next_ds": point.next_ds, "iterations": point.iterations,
               "ds": point.ds, "probe": point.probe, "curvature": point.curvature,
               "branch": point.branch, "negative": negative, "scene": scene_key}
    np.savez(partial, x=point.x.getArray(readonly=True), t_u=t_u.getArray(readonly=True),
             scalars=json.dumps(scalars))
    os.replace(partial, target)
    comm.barrier()


def load_path_state(directory: Path, comm: MPI.Comm, problem, scene_key: str):
    """The saved point (as a ``PathPoint``) and its negative-eigenvalue count."""
    from fenics_kl.solvers.continuation import PathPoint

    target = _path(directory, comm)
    found = comm.allreduce(1 if target.exists() else 0)
    if found != comm.size:
        raise ResumeError(f"{directory}: no saved path state for {comm.size} rank(s) "
                          "(a run resumes on the rank count it was started with)")
    data = np.load(target)
    scalars = json.loads(str(data["scalars"]))
    steps = comm.allgather(scalars["step"])
    if scalars["scene"] != scene_key:
        raise ResumeError(f"{directory}: the saved state belongs to a different scene")
    if len(set(steps)) != 1:
        raise ResumeError(f"{directory}: the ranks saved different steps {sorted(set(steps))}")
    x = problem.create_vector()
    x.setArray(data["x"])
    t_u = problem.create_vector()
    t_u.setArray(data["t_u"])
    point = PathPoint(step=scalars["step"], x=x, load=scalars["load"],
                      arclength=scalars["arclength"], tangent=(t_u, scalars["t_load"]),
                      iterations=scalars["iterations"], ds=scalars["ds"], probe=scalars["probe"],
                      next_ds=scalars["next_ds"], curvature=scalars.get("curvature", 0.0),
                      branch=scalars.get("branch", 0))
    return point, scalars["negative"]
