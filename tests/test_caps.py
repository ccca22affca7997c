"""Clamped spherical caps under follower pressure, axisymmetric model (paper, Table 4).

R = 1 m, h = 2 mm, E = 70 GPa, nu = 0.3, rho = 2700 kg/m^3, base radius a for the
shallowness lambda = 3, 4, 5; 30 cubic elements. References (independent of this code):
limit pressures of Table 4 in units of the classical pressure
p_cl = 2E / sqrt(3 (1 - nu^2)) (h / R)^2, and the zero-load fundamental frequencies.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import ufl
from dolfinx import fem
from petsc4py import PETSc

from fenics_kl.constitutive import Material
from fenics_kl.models.axisymmetric import INNER, OUTER, build_meridian
from fenics_kl.models.problem import ShellModel, ShellProblem
from fenics_kl.solvers import continuation, newton, stability
from fenics_kl.terms import elastic, inertia, kink, loads

R, THICKNESS, YOUNG, POISSON, DENSITY = 1.0, 0.002, 70e9, 0.3, 2700.0
P_CL = 2 * YOUNG / math.sqrt(3 * (1 - POISSON**2)) * (THICKNESS / R) ** 2
BASE_RADIUS = {3: 0.0738, 4: 0.0983, 5: 0.1228, 6: 0.1473, 7: 0.1719, 8: 0.1964}
#: Table 4: (upper, lower) limit pressures / p_cl; lambda = 3 has none
TABLE4 = {3: None, 4: (0.5648, 0.4247), 5: (0.6168, 0.2846)}
#: fundamental frequency at zero load, Hz
FREQUENCY0 = {3: 1462.9, 4: 1237.5, 5: 1139.4}


def rise(shallowness: int) -> float:
    alpha = math.asin(BASE_RADIUS[shallowness] / R)
    return R * (1 - math.cos(alpha))


def build_cap(shallowness: int, elements: int = 30, degree: int = 3):
    """ShellProblem of the clamped cap; returns (problem, apex control vector c: c . u = u_z)."""
    alpha = math.asin(BASE_RADIUS[shallowness] / R)
    disc = build_meridian(
        lambda xi: (R * np.sin(alpha * xi), R * np.cos(alpha * xi) - R * np.cos(alpha)),
        elements,
        degree,
    )

    def constant(value):
        return fem.Constant(disc.mesh, PETSc.ScalarType(value))

    material = Material(constant(YOUNG), constant(POISSON), constant(THICKNESS), constant(DENSITY))
    u = fem.Function(disc.V, name="u")
    penalty = constant(8.0)
    energy = elastic.strain_energy(disc, u, material)
    energy += kink.interior_kink_energy(disc, u, material, penalty)
    energy += kink.clamped_kink_energy(disc, u, material, disc.edge(OUTER), penalty)
    # the apex symmetry kink term stays out: only u_r = 0 at the axis
    V = disc.V
    fdim = disc.mesh.topology.dim - 1
    outer = disc.facet_tags.find(OUTER)
    inner = disc.facet_tags.find(INNER)
    clamped = fem.dirichletbc(np.zeros(2), fem.locate_dofs_topological(V, fdim, outer), V)
    axis = fem.dirichletbc(
        PETSc.ScalarType(0), fem.locate_dofs_topological(V.sub(0), fdim, inner), V.sub(0)
    )
    mass = inertia.mass_form(disc, ufl.TrialFunction(V), ufl.TestFunction(V), material)
    model = ShellModel(
        disc, material, u, constant(0.0), energy,
        loads.follower_pressure_potential(disc, u), [clamped, axis], 6, mass=mass,
    )
    problem = ShellProblem(model)
    apex = fem.locate_dofs_topological(V.sub(1), fdim, inner)
    c = problem.create_vector()
    c.set(0.0)
    owned = apex[apex < c.getLocalSize()]
    c.setValues(owned + c.getOwnershipRange()[0], np.ones(owned.size))
    c.assemble()
    return problem, c


def trace_cap(shallowness: int) -> dict:
    """Path from zero load to the inverted state (apex deflection 2 x rise), with stability;
    the step controls are the defaults (those of a scene that sets none)."""
    problem, apex = build_cap(shallowness)
    x0 = problem.create_vector()
    x0.set(0.0)
    settings = continuation.ContinuationSettings(
        load_scale=P_CL,
        probe=lambda x, load: -problem.inner(apex, x), probe_target=2 * rise(shallowness),
    )
    start = time.perf_counter()
    path = continuation.Continuation(problem, x0, 0.0, settings)
    monitor = stability.StabilityMonitor(problem, nev=2)
    points = list(stability.follow(path, monitor))
    return {
        "points": points,
        "critical": [cp for p in points for cp in p.critical],
        "status": path.status,
        "failed": path.failed_increments,
        "seconds": time.perf_counter() - start,
    }


@pytest.fixture(scope="module")
def caps() -> dict[int, dict]:
    return {shallowness: trace_cap(shallowness) for shallowness in (3, 4, 5)}


def lowest_frequencies(run: dict) -> np.ndarray:
    return np.array([p.state.frequencies[0] for p in run["points"]])


@pytest.mark.parametrize("shallowness", [3, 4, 5])
def test_path_reaches_inverted_state_without_failure(caps, shallowness):
    run = caps[shallowness]
    assert run["status"].startswith("probe passed"), run["status"]
    assert run["failed"] == 0
    assert all(not p.state.message for p in run["points"])  # every eigensolve converged


@pytest.mark.parametrize("shallowness", [3, 4, 5])
def test_zero_load_frequency(caps, shallowness):
    frequency = caps[shallowness]["points"][0].state.frequencies[0]
    assert frequency == pytest.approx(FREQUENCY0[shallowness], rel=5e-3)


def test_shallow_cap_is_monotone_and_stable(caps):
    run = caps[3]
    assert run["critical"] == []
    assert all(p.state.negative == 0 for p in run["points"])
    assert lowest_frequencies(run).min() > 0.1 * FREQUENCY0[3]
    loads = np.array([p.point.load for p in run["points"]])
    assert np.all(np.diff(loads) > 0)


@pytest.mark.parametrize("shallowness", [4, 5])
def test_limit_pressures_match_table4(caps, shallowness):
    critical = caps[shallowness]["critical"]
    assert [cp.kind for cp in critical] == ["limit", "limit"]
    upper, lower = (cp.point.load / P_CL for cp in critical)
    assert upper == pytest.approx(TABLE4[shallowness][0], rel=1e-2)
    assert lower == pytest.approx(TABLE4[shallowness][1], rel=1e-2)
    assert [(cp.negative_before, cp.negative_after) for cp in critical] == [(0, 1), (1, 0)]


@pytest.mark.parametrize("shallowness", [4, 5])
def test_lowest_frequency_crosses_zero_at_limit_points(caps, shallowness):
    run = caps[shallowness]
    frequencies = lowest_frequencies(run)
    signs = np.sign(frequencies)
    crossings = np.flatnonzero(signs[1:] != signs[:-1]) + 1  # first step past each crossing
    steps_with_critical = [i for i, p in enumerate(run["points"]) if p.critical]
    assert list(crossings) == steps_with_critical
    for i in steps_with_critical:  # located between the two steps, frequency ~ 0 there
        (cp,) = run["points"][i].critical
        before, after = run["points"][i - 1].point, run["points"][i].point
        assert before.arclength < cp.point.arclength < after.arclength
        assert abs(cp.frequency) < 1e-2 * FREQUENCY0[shallowness]


@pytest.mark.parametrize("shallowness", [6, 7, 8])
def test_deep_caps_traced_to_inverted_state(shallowness):
    """lambda = 8 has a near-cusp turn (two limit points 1e-9 apart in load at 0.986 p_cl,
    the critical mode doing almost no work on the load) that the curvature-extrapolating step
    control passes without a failed corrector."""
    run = trace_cap(shallowness)
    assert run["status"].startswith("probe passed"), run["status"]
    assert len(run["critical"]) >= 2 and all(cp.kind == "limit" for cp in run["critical"])
    assert run["failed"] == 0


def test_newton_rate_on_the_cap():
    """Full Newton at 0.3 p_cl from the reference state: quadratic in the energy norm."""
    problem, _ = build_cap(4)
    x = problem.create_vector()
    x.set(0.0)
    result = newton.solve(problem, x, 0.3 * P_CL)
    assert result.converged, result.reason
    e = np.array(result.energy_norms) / result.energy_norms[0]
    assert e.min() < 1e-18
    e = e[e > 1e-18]  # above the round-off floor (~1e-23 here)
    rates = np.log(e[2:]) / np.log(e[1:-1])  # log e_{k+1} / log e_k -> 2
    assert rates[-1] == pytest.approx(2.0, abs=0.2)
