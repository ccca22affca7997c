"""Issue 3, the strip roll-up: a cantilever strip under an end moment closes into a circle.

``scenes/strip-rollup.toml`` (L = 10, b = 1, h = 0.1, E = 1.2e6, nu = 0, clamped root, edge
moment on the tip, P2 64 x 6) is run through the CLI. Pure bending with nu = 0 bends the strip
into a circular arc of curvature ``kappa = M / EI``, ``EI = E h^3 / 12`` per unit width; the
closed form (no published number needed) is, for the tip at arclength L,

    x = sin(kappa L) / kappa,  z = (1 - cos(kappa L)) / kappa,

so at ``M = 2 pi EI / L`` the tip is back at the root (``ux = -L``, ``uz = 0``) and at half
that moment on the semicircle of radius ``L / pi`` (``ux = -L``, ``uz = 2 L / pi``). Both are
asserted to 1e-3 L, the full roll-up in at most 5 load steps.
"""

from __future__ import annotations

import math

import pytest

from fenics_kl.scene import SceneError, parse_scene

L, EI = 10.0, 1.2e6 * 0.1**3 / 12
FULL = 2 * math.pi * EI / L


def tip(curvature: float) -> tuple[float, float]:
    """Closed-form tip displacement (ux, uz) of the arc of curvature ``curvature``."""
    if curvature == 0:
        return 0.0, 0.0
    return math.sin(curvature * L) / curvature - L, (1 - math.cos(curvature * L)) / curvature


def test_strip_rolls_up_into_a_circle(shipped_run):
    summary, rows = shipped_run("strip-rollup")  # the run tests/test_references.py checks
    assert summary["converged"], summary.get("error")
    assert summary["load"] == pytest.approx(FULL)
    assert len(rows) <= 5
    assert summary["failed_increments"] == 0
    final = rows[-1]
    assert final["load"] == pytest.approx(FULL)
    assert abs(final["ux_tip"] + L) <= 1e-3 * L
    assert abs(final["uz_tip"]) <= 1e-3 * L
    half = next(row for row in rows if row["load"] == pytest.approx(FULL / 2))
    assert abs(half["ux_tip"] + L) <= 1e-3 * L
    assert abs(half["uz_tip"] - 2 * L / math.pi) <= 1e-3 * L
    for row in rows:  # every recorded state on its arc
        ux, uz = tip(row["load"] / EI)
        assert abs(row["ux_tip"] - ux) <= 1e-3 * L and abs(row["uz_tip"] - uz) <= 1e-3 * L


def test_edge_moment_bends_a_disk_into_a_bowl():
    """The same edge-moment term on the meridian model: a simply supported disk under a
    uniform edge moment ``M`` bends into the paraboloid ``w(r) = -M (a^2 - r^2) / (2 D (1 +
    nu))`` (Kirchhoff plate, pure bending); positive ``M`` rolls the edge towards the
    reference normal (+z), so the centre drops. Small load (w / h = 1e-2), P3, 30 elements."""
    from fenics_kl.models.build import build_model
    from fenics_kl.models.problem import ShellProblem
    from fenics_kl.solvers import newton

    E, nu, h, a = 1.0e6, 0.3, 0.01, 1.0
    D = E * h**3 / (12 * (1 - nu**2))
    M = 2e-2 * h * D * (1 + nu) / a**2
    scene = parse_scene({
        "scene": {"name": "disk-moment", "model": "axisymmetric"},
        "geometry": {"kind": "disk", "radius": a},
        "material": {"E": E, "nu": nu, "thickness": h},
        "boundary": {"edge": "simply_supported"},
        "loads": {"moment": {"boundary": "edge", "magnitude": M}},
        "probes": {"w_centre": {"point": [0.0, 0.0], "component": "uz"}},
    }, "disk-moment")
    model = build_model(scene)
    assert "edge moment (exact conormal rotation)" in model.terms
    problem = ShellProblem(model)
    x = problem.create_vector()
    x.set(0.0)
    result = newton.solve(problem, x, M, rtol=1e-12)
    assert result.converged, result.reason
    problem.set_state(x, M)
    exact = -M * a**2 / (2 * D * (1 + nu))
    assert model.probes[0].value(model.u) == pytest.approx(exact, rel=1e-3)


def test_moment_boundary_is_validated():
    data = {
        "scene": {"name": "bad", "model": "surface"},
        "geometry": {"kind": "strip", "L": 1.0, "b": 0.1},
        "material": {"E": 1.0, "nu": 0.0, "thickness": 0.01},
        "loads": {"moment": {"boundary": "nowhere", "magnitude": 1.0}},
    }
    with pytest.raises(SceneError, match=r"loads\.moment\.boundary: 'nowhere'"):
        parse_scene(data, "bad.toml")
    data["loads"]["moment"] = {"boundary": "tip"}
    with pytest.raises(SceneError, match=r"loads\.moment\.magnitude: missing"):
        parse_scene(data, "bad.toml")
