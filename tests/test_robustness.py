"""Hard cases stay numerically stable: very thin caps (meridian model) and barrel vaults
(surface model), the interior-penalty constant over a decade (meridian cap, surface roof and
plate), randomly distorted surface meshes."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from conftest import SCENES
from thin_sweep import solved_probe

from fenics_kl.models.problem import ShellProblem
from fenics_kl.solvers import newton

BASE = tomllib.loads((SCENES / "cap-lambda5.toml").read_text())


def apex_deflection(slenderness: float, elements: int, degree: int, penalty: float = 8.0):
    """Clamped cap R = 1, a = 0.3, R/h given, follower pressure 1% of p_cl (linear range)."""
    data = {name: dict(table) for name, table in BASE.items()}
    thickness = 1.0 / slenderness
    rise = 1 - math.sqrt(1 - 0.3**2)
    pressure = 0.01 * 2 * 70e9 / math.sqrt(3 * (1 - 0.3**2)) * thickness**2
    data.update(
        scene={"name": "thin", "model": "axisymmetric", "analysis": "static"},
        geometry={"kind": "spherical_cap", "R": 1.0, "a": 0.3},
        mesh={"elements": elements, "degree": degree},
        stability={}, path={}, solver={"penalty": penalty},
        loads={"pressure": {"magnitude": pressure}},
        probes={"w_apex": {"point": [0.0, rise], "component": "uz", "scale": -1.0}},
    )
    data["material"] = dict(data["material"], thickness=thickness)
    return solved_probe(data, "thin-cap", pressure)


# measured errors with 30 elements against 240 cubic elements (R/h = 1e2, 1e3, 1e4):
# P2 9.3e-4, 1.4e-3, 1.5e-3; P3 1.9e-8, 8.2e-6, 2.9e-4; P4 1.3e-11, 6.0e-9, 4.5e-6.
# The growth with R/h at fixed mesh is membrane locking; each degree up removes about two
# orders of it. Bounds asserted (a few times the measured values):
BOUNDS = {2: 5e-3, 3: 1e-3, 4: 2e-5}


@pytest.mark.parametrize("slenderness", [1e2, 1e3, 1e4])
def test_thin_caps_converge_within_bounds_per_degree(slenderness):
    reference, _ = apex_deflection(slenderness, 240, 3)
    for degree, bound in BOUNDS.items():
        value, result = apex_deflection(slenderness, 30, degree)
        assert result.converged and result.iterations <= 6, result.reason
        assert abs(value - reference) <= bound * abs(reference), (degree, value, reference)


def test_results_insensitive_to_the_penalty_over_a_decade():
    """Penalty constant 3 to 30 (the documented default is 8): the apex deflection of the
    R/h = 1000 cap (P3, 30 elements) stays within 2e-5 relative of the alpha = 8 result, the
    size of its discretisation error (8.2e-6 against the fine mesh; alpha = 3 moves it 6.6e-6)."""
    central, _ = apex_deflection(1e3, 30, 3, penalty=8.0)
    for penalty in (3.0, 30.0):
        value, result = apex_deflection(1e3, 30, 3, penalty=penalty)
        assert result.converged
        assert value == pytest.approx(central, rel=2e-5)


def scordelis_lo_deflection(penalty: float = 8.0, **mesh) -> tuple[float, newton.NewtonResult]:
    """Free-edge midpoint deflection of ``scenes/scordelis-lo.toml`` (P2, 16 x 16 quarter),
    with the ``[solver] penalty`` and ``[mesh]`` keys given."""
    data = tomllib.loads((SCENES / "scordelis-lo.toml").read_text())
    data["solver"] = {"penalty": penalty}
    data["mesh"].update(mesh)
    return solved_probe(data, "scordelis-lo", 90.0)


@pytest.mark.parametrize("penalty", [5.0, 8.0, 16.0, 50.0])
def test_scordelis_lo_insensitive_to_the_penalty_over_a_decade(penalty):
    """Surface model, penalty 5 to 50 (default 8; P2 uses it as is): the Scordelis–Lo
    free-edge deflection stays within 1% of the converged Kirchhoff–Love 0.3006 (the tolerance
    of the benchmark at this mesh). Measured 1.0007 (5) ... 0.9923 (50) of 0.3006; the large-
    penalty limit is the 16 x 16 discretisation error (0.992 at 100). Below about 4 the
    consistency term is no longer dominated (3: 1.045, 2: 0.883): the range ends there."""
    value, result = scordelis_lo_deflection(penalty)
    assert result.converged, result.reason
    assert value == pytest.approx(0.3006, rel=0.01)


@pytest.mark.parametrize("penalty", [3.0, 8.0, 30.0])
def test_clamped_plate_insensitive_to_the_penalty_over_a_decade(penalty):
    """Surface model, clamped square plate (P3, 8 x 8, uniform load in the linear range) with
    penalty 3 to 30: the centre deflection stays within 1% of Timoshenko's 0.00126532 q a^4/D
    (measured 0.9995 (3), 0.9973 (8), 0.9960 (16), 0.9937 (50)); the clamped edge's Nitsche
    term uses the same constant, so this covers it too."""
    from test_surface import SIDES, D, centre_deflection, scene
    from test_surface import solve as newton_lu

    from fenics_kl.models.surface import build_model as build_surface

    q = 1e-3 * D
    plate = scene({"kind": "rectangular_plate", "Lx": 1.0, "Ly": 1.0},
                  boundary={side: "clamped" for side in SIDES}, degree=3, elements=8, pressure=q)
    plate.solver["penalty"] = penalty
    model = build_surface(plate)
    newton_lu(ShellProblem(model), q)
    assert -centre_deflection(model) == pytest.approx(0.00126532 * q / D, rel=0.01)


@pytest.mark.parametrize("seed", [0, 1])
def test_distorted_mesh_changes_scordelis_lo_little(seed):
    """Interior vertices of the 16 x 16 quarter moved at random by 20% of their shortest edge
    (``[mesh] distortion = 0.2``), on the cylinder still: the free-edge deflection moves by less
    than 0.5% from the undistorted mesh's and stays within 1% of 0.3006 (measured: -0.14% and
    -0.20% for seeds 0 and 1; the undistorted 16 x 16 is 0.36% low)."""
    from fenics_kl.geometry.surfaces import Distortion, scordelis_lo

    regular = scordelis_lo(elements=16).mesh.geometry.x
    distorted = scordelis_lo(elements=16, distortion=Distortion(0.2, seed)).mesh.geometry.x
    # the same input numbering in serial: vertex by vertex, moves of 20% of h = 25/16 at most
    moves = np.linalg.norm(distorted - regular, axis=1)
    assert 0.15 * 25 / 16 < moves.max() <= 0.2 * 25 / 16 * (1 + 1e-9)
    across = round(25 * np.radians(40) / (25 / 16))  # 11 elements along the arc
    assert np.count_nonzero(moves) == (16 - 1) * (across - 1)  # every interior vertex moved
    radius = np.hypot(distorted[:, 1], distorted[:, 2])
    assert np.allclose(radius, 25.0, rtol=0, atol=1e-12)  # exactly on the cylinder

    reference, _ = scordelis_lo_deflection()
    value, result = scordelis_lo_deflection(distortion=0.2, seed=seed)
    assert result.converged, result.reason
    assert value == pytest.approx(reference, rel=0.005)
    assert value == pytest.approx(0.3006, rel=0.01)


@pytest.mark.slow
def test_thin_barrel_vault_locking_per_degree():
    """Scordelis–Lo vault with R/h = 1e2, 1e3, 1e4 (``scripts/thin_sweep.py``) at the fixed
    16-element quarter mesh against P3 on 32 elements of the same problem (within 2.1e-3 of
    P3 on 64 at R/h = 1e4). Measured errors: P2 4.3e-3, 0.23, 0.63 (membrane locking, from
    R/h ~ 1e3 on); P3 7.1e-4, 7.1e-4, 1.8e-2 (it removes most of it; the rest at 1e4 is
    locking or the thin free-edge layer). Bounds asserted: a few times the measured values."""
    from thin_sweep import sweep

    rows = sweep([1e2, 1e3, 1e4], elements=16, reference_elements=32)
    for row in rows:
        assert 0 < row["P2 newton"] <= 5 and 0 < row["P3 newton"] <= 5, row
    p2 = [row["P2 error"] for row in rows]
    p3 = [row["P3 error"] for row in rows]
    assert p2[0] <= 1e-2 and p3[0] <= 3e-3 and p3[1] <= 3e-3 and p3[2] <= 4e-2, rows
    assert p2[0] < p2[1] < p2[2] and p2[2] >= 10 * p2[0], rows  # P2 locks
    assert p3[1] <= 0.05 * p2[1] and p3[2] <= 0.1 * p2[2], rows  # P3 stays far below
