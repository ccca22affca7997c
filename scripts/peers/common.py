"""What the peer scripts share (issue 14): the problem data read from the project's scenes,
the references from ``scripts/accuracy_vs_cost.py``, and the JSON record they print.

Stdlib only: the peer scripts run in the peers' virtual environment on the host
(``scripts/peers/setup``), not in the Debian toolchain. Every peer script prints one JSON
object as its last line of standard output (:func:`emit`)::

    {"peer": "ngsolve", "version": "6.2.2608", "problem": "scordelis-lo",
     "quantity": "...", "reference": 0.3006, "source": "...", "tolerance": 0.001,
     "threads": 2, "import_s": 1.2,
     "runs": [{"label": "...", "dofs": 630, "value": 0.30059, "error": 3e-05,
               "seconds": 0.3, "cpu_seconds": 0.5, "steps": 1, "iterations": 1, ...}, ...],
     "best": <the fastest run with error <= tolerance, or null>}

``seconds`` is the wall time of building the model and solving (meshing included), the
Python import excluded; for a path it is the time to the first limit point.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

from accuracy_vs_cost import PROBLEMS  # noqa: E402  (the references, stated once)

#: the relative error the benchmark asks of every code (issue 14: within 0.1 %)
TOLERANCE = 1e-3


def scene(name: str) -> dict:
    """The project's shipped ``scenes/<name>.toml`` (the peers solve the same problem)."""
    return tomllib.loads((ROOT / "scenes" / f"{name}.toml").read_text())


def shell_data(problem: str) -> dict:
    """The cylindrical shell of ``PROBLEMS[problem]``'s scene: ``R``, ``L``, ``phi`` (the half
    opening angle in radians: a ``cylinder`` scene states the full opening, a
    ``scordelis_lo`` scene the half), ``h``, ``E``, ``nu``, and where the scene has a
    self-weight its magnitude ``q`` and ``direction``."""
    data = scene(PROBLEMS[problem].scene)
    geometry, material = data["geometry"], data["material"]
    half = 0.5 if geometry["kind"] == "cylinder" else 1.0
    shell = {"R": geometry["R"], "L": geometry["L"], "phi": half * math.radians(geometry["angle"]),
             "h": material["thickness"], "E": material["E"], "nu": material["nu"]}
    weight = data["loads"].get("self_weight")
    if weight is not None:
        shell["q"], shell["direction"] = weight["magnitude"], weight["direction"]
    return shell


#: the force unit of the hinged roof's published limit (Sze, Liu & Lo 2004: P / 3000 N), on
#: the whole roof (the shipped scene models a quarter: its structure_load is the whole one)
ROOF_FORCE_UNIT = 3000.0


def reference(problem: str) -> tuple[float, str, str]:
    """(reference value, source, quantity) of ``PROBLEMS[problem]``; the roof's limit load in
    N (the published value is in units of the scene's 3000 N force)."""
    entry = PROBLEMS[problem]
    value = entry.reference
    if problem == "hinged-roof":
        value *= ROOF_FORCE_UNIT
        return value, entry.source, "first limit load [N]"
    return value, entry.source, entry.quantity


def relative_error(value: float, ref: float) -> float:
    """|value / reference - 1|, as ``scripts/accuracy_vs_cost.py`` measures the error."""
    return abs(value / ref - 1.0)


def fastest_within(runs: list[dict], tolerance: float) -> dict | None:
    """The run of least ``seconds`` among those with ``error <= tolerance``."""
    within = [r for r in runs if r.get("error") is not None and r["error"] <= tolerance]
    return min(within, key=lambda r: r["seconds"]) if within else None


def emit(peer: str, version: str, problem: str, runs: list[dict], threads: int,
         import_s: float, tolerance: float = TOLERANCE, **extra) -> None:
    """Print the record of the module docstring as the last line of standard output."""
    ref, source, quantity = reference(problem)
    record = {"peer": peer, "version": version, "problem": problem, "quantity": quantity,
              "reference": ref, "source": source, "tolerance": tolerance, "threads": threads,
              "import_s": import_s, "load_average": os.getloadavg()[0], **extra,
              "runs": runs, "best": fastest_within(runs, tolerance)}
    sys.stdout.flush()
    print(json.dumps(record), flush=True)


def progress(text: str) -> None:
    """A human-readable line on standard error (standard output is the record's)."""
    print(f"# {text}", file=sys.stderr, flush=True)
