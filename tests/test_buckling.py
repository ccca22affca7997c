"""Linearised buckling (``analysis = "buckling"``, :mod:`fenics_kl.solvers.buckling`).

The axially compressed cylinder of seed section 10.10 (Table 5) on the meridian model: its
critical mode is the axisymmetric ring wave, and for a long cylinder the critical line load
is the classical ``N_cl = E h^2 / (R sqrt(3 (1 - nu^2)))``. Measured with
``scenes/cylinder-buckling.toml`` (R/h = 100, L = 2 R, 80 cubic elements, 482 dofs):
0.99532 N_cl (0.99568 with 40 elements, 0.99529 with 160; 0.99496 for L = 3 R). The ends'
prebuckling bending (restrained Poisson expansion) and the finite length move it by a few
tenths of a percent; the tolerance is 1 %. With the loaded end free instead, the mode is an
edge buckle at half the classical load (Hetenyi's semi-infinite beam on an elastic foundation
with a free end: 0.5004 measured), which the same test must not accept.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from tests.conftest import SCENES

E, NU, H, R = 2.1e11, 0.3, 0.01, 1.0
N_CLASSICAL = E * H**2 / (R * math.sqrt(3 * (1 - NU**2)))


def _problem(**boundary):
    from fenics_kl.models.build import build_model
    from fenics_kl.models.problem import ShellProblem
    from fenics_kl.scene import parse_scene

    data = tomllib.loads((SCENES / "cylinder-buckling.toml").read_text())
    data["boundary"].update(boundary)
    data["mesh"]["elements"] = 40
    return ShellProblem(build_model(parse_scene(data, "cylinder-buckling.toml")))


def test_cylinder_buckling_scene_matches_classical_load(shipped_run):
    """The lowest load against N_cl is the scene's [reference] (tests/test_references.py,
    the same run); here the rest of the buckling summary and the prestress."""
    summary, rows = shipped_run("cylinder-buckling")
    assert summary["converged"] and summary["analysis"] == "buckling"
    factors = np.asarray(summary["buckling_factors"])
    assert factors.size == 3 and np.all(np.diff(factors) >= 0)
    assert summary["buckling_multipliers"][0] * summary["reference_load"] == pytest.approx(
        factors[0], rel=1e-12)
    # the prestress (step 0 of path.csv): the Poisson expansion nu N R / (E h) away from the ends
    reference = summary["reference_load"]
    assert rows[0]["load"] == reference
    assert rows[0]["ur_mid"] == pytest.approx(NU * reference * R / (E * H), rel=1e-3)


def test_buckling_is_independent_of_reference_load_and_sees_edge_buckling():
    """mu P_ref does not depend on P_ref (the symmetric difference cancels even terms), and
    a free loaded end halves the critical load (edge buckling)."""
    from fenics_kl.solvers.buckling import linearised_buckling

    problem = _problem()
    small = linearised_buckling(problem, 1e-3 * N_CLASSICAL, nev=2).critical_loads
    large = linearised_buckling(problem, 0.5 * N_CLASSICAL, nev=2).critical_loads
    assert small[0] / N_CLASSICAL == pytest.approx(1.0, abs=0.01)  # classical value
    assert large == pytest.approx(small, rel=1e-3)
    free = linearised_buckling(_problem(top="free"), N_CLASSICAL, nev=1).critical_loads
    assert free[0] / N_CLASSICAL == pytest.approx(0.5, abs=0.01)
