"""Branch switching on a shell: Euler's elastica from the surface model (issue 5).

``scenes/elastica-branch.toml``: a cantilever strip under a dead compressive end load. The
straight path bifurcates at P_cr = pi^2 EI / (4 L^2); the run switches onto the buckled
branch along the critical mode and follows it. Reference (independent of this code): the
elastica of the cantilever (Timoshenko & Gere, Theory of Elastic Stability, 2nd ed. section
2.7), with k = sin(alpha / 2), alpha the tip rotation:

    P / P_cr = (2 K(k) / pi)^2,   tip deflection / L = 2 k / K(k),
    tip shortening / L = 2 (1 - E(k) / K(k)),

K, E the complete elliptic integrals (scipy.special, in fenics_kl.references.elastica). The
strip is inextensible in the elastica and nearly so here (axial strain ~ P / E h = 2e-5).
"""

from __future__ import annotations

import math

import pytest

from fenics_kl.references import elastica, elastica_modulus

L, WIDTH, THICKNESS, YOUNG = 10.0, 1.0, 0.1, 1.2e6
P_CR = math.pi**2 * YOUNG * THICKNESS**3 / 12 / (4 * L**2)  # per unit width


@pytest.mark.slow
def test_elastica_by_branch_switching(shipped_run):
    """The critical load itself is the scene's [reference] (tests/test_references.py); here
    the switch and the whole secondary branch against the elastica."""
    summary, rows = shipped_run("elastica-branch")
    assert summary["status"].startswith("probe passed"), summary["status"]
    assert summary["failed_increments"] == 0
    (critical,) = summary["limit_points"]
    assert critical["kind"] == "bifurcation" and critical["work_ratio"] < 1e-8
    assert summary["branch_switch"]["step"] == critical["step"] + 1
    secondary = [r for r in rows if r["branch"] == 1]
    assert len(secondary) > 20
    assert all(r["negative_eigenvalues"] == 0 for r in secondary)  # the elastica is stable
    checked = 0
    for row in secondary:
        deflection = abs(row["uz_tip"]) / L
        if deflection < 0.05:  # near the bifurcation the mode is still small
            continue
        load_ratio, _, shortening = elastica(elastica_modulus(deflection))
        assert row["load"] / (P_CR * WIDTH) == pytest.approx(load_ratio, rel=2e-3)
        # plus at most the axial strain P / E h of the (extensible) strip
        strain = row["load"] / (YOUNG * THICKNESS)
        assert abs(-row["ux_tip"] / L - shortening) <= 1e-2 * shortening + strain
        checked += 1
    assert checked > 10 and max(abs(r["uz_tip"]) for r in secondary) > 0.69 * L
