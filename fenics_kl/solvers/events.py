"""What a path analysis reports as it goes: immutable events, each carrying its own state.

:func:`fenics_kl.solvers.stability.follow` yields a :class:`~fenics_kl.solvers.stability.
StablePoint` per converged point (with its stability and the critical points located since
the point before; the first point of a secondary branch after a switch is one with
``point.branch = 1``) and a :class:`Failure` when something the path was asked to do could
not be done (the path goes on where it was); the analysis reports each (``summary.json``
and the console).
"""

from __future__ import annotations

from dataclasses import dataclass

from fenics_kl.solvers.continuation import PathPoint


@dataclass(frozen=True)
class Failure:
    """A step of the path analysis that failed (e.g. ``what = "branch switch"``) at the path
    point ``point`` (its state: ``point.x``, ``point.load``); ``reason`` says why."""

    what: str
    point: PathPoint
    load: float  # where it was tried (a branch switch: the located bifurcation's load)
    reason: str

    @property
    def step(self) -> int:
        return self.point.step
