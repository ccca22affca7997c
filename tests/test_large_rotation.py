"""Issue 9, large rotations: the exact measures of a *loaded* shell are objective (Theorem 2).

A cantilever strip is solved under a generic end load (tension, in-plane and transverse shear:
every membrane and bending strain component is nonzero); its deformed placement is then
rotated by 90 degrees about a generic axis and translated, ``u' = Q (X + u) + c - X`` (exact in
the displacement space, whose reference field ``X`` lies in the same space). The membrane and
bending strain fields of ``fenics_kl.terms.elastic.strains``, the strain energy and the
interior kink energy must be those of the unrotated state to round-off: compared through
assembled integrals of the squares of the fields and the energies (relative 1e-12; the kink
energy relative to the internal energy it is part of), and of the squares of the fields'
differences. The clamped-edge Nitsche term is a boundary condition, deliberately not
invariant (the clamp fixes the orientation), and is left out.

The solve reuses the compiled P2 clamped-strip form of ``scenes/cantilever-shear.toml`` (the
mesh, the load vector and constants do not enter the generated code); the comparisons are one
scalar form whose terms are selected by constant weights.
"""

from __future__ import annotations

import tomllib

import numpy as np
import ufl
from conftest import SCENES
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from fenics_kl.models.assembly import penalty_for_degree
from fenics_kl.models.problem import JIT_OPTIONS, ShellProblem
from fenics_kl.models.surface import build_model
from fenics_kl.scene import parse_scene
from fenics_kl.solvers import newton
from fenics_kl.terms import elastic, kink


def rotation(axis, angle):
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def scaled(weight, form: ufl.Form) -> ufl.Form:
    """``weight * form``, integral by integral (a constant factor on every integrand)."""
    return ufl.Form([integral.reconstruct(integrand=weight * integral.integrand())
                     for integral in form.integrals()])


def loaded_strip():
    """The cantilever-shear scene on a coarse mesh under tension + in-plane + transverse shear."""
    data = tomllib.loads((SCENES / "cantilever-shear.toml").read_text())
    data["mesh"]["elements"] = 8
    data["loads"]["line"] = [{"boundary": "tip", "force": [1200.0, 40.0, 90.0]}]
    data["solver"].pop("load_steps")
    model = build_model(parse_scene(data, "cantilever-shear (coarse, generic load)"))
    problem = ShellProblem(model)
    full = float(np.linalg.norm([1200.0, 40.0, 90.0]))
    x = problem.create_vector()
    x.set(0.0)
    for load in np.linspace(full / 8, full, 8):  # load steps, as the scene's own
        result = newton.solve(problem, x, load)
        assert result.converged, result.reason
    problem.set_state(x, full)
    return model


def test_loaded_shell_rigidly_rotated_has_the_same_strains():
    model = loaded_strip()
    disc, material = model.disc, model.material
    V = disc.V
    first, second = fem.Function(V), fem.Function(V)
    eps1, kappa1 = elastic.strains(disc, first)
    eps2, kappa2 = elastic.strains(disc, second)
    weights = [fem.Constant(disc.mesh, PETSc.ScalarType(0.0)) for _ in range(6)]
    penalty = fem.Constant(disc.mesh, PETSc.ScalarType(penalty_for_degree(8.0, disc.degree)))
    density, dx = disc.area_density, disc.dx
    functional = (
        weights[0] * ufl.inner(eps1, eps1) * density * dx
        + weights[1] * ufl.inner(kappa1, kappa1) * density * dx
        + weights[2] * ufl.inner(eps1 - eps2, eps1 - eps2) * density * dx
        + weights[3] * ufl.inner(kappa1 - kappa2, kappa1 - kappa2) * density * dx
        + scaled(weights[4], elastic.strain_energy(disc, first, material))
        + scaled(weights[5], kink.interior_kink_energy(disc, first, material, penalty))
    )
    form = fem.form(functional, jit_options=JIT_OPTIONS)

    def integral(index, u, other=None):
        first.x.array[:] = u
        second.x.array[:] = u if other is None else other
        for i, weight in enumerate(weights):
            weight.value = 1.0 if i == index else 0.0
        return disc.mesh.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    u = model.u.x.array.copy()
    X = disc.X.x.array.reshape(-1, 3)
    Q = rotation([1.0, -2.0, 0.7], np.pi / 2)
    c = np.array([0.3, -1.7, 2.2])
    moved = ((X + u.reshape(-1, 3)) @ Q.T + c - X).ravel()
    assert np.max(np.abs(moved - u)) > 5.0  # a large motion, not a perturbation

    for index, name in ((0, "membrane"), (1, "bending"), (4, "strain energy")):
        value, rotated = integral(index, u), integral(index, moved)
        print(f"{name}: {value:.6e}, relative change {abs(rotated - value) / value:.1e}")
        assert value > 0, name
        assert abs(rotated - value) <= 1e-12 * value, (name, value, rotated)
    # the interior kink energy (consistency part of either sign, kinks computed from nearly
    # cancelling unit conormals: absolute round-off) against the energy it belongs to
    energy, kink_energy = integral(4, u), integral(5, u)
    assert kink_energy != 0
    change = abs(integral(5, moved) - kink_energy) / (energy + abs(kink_energy))
    print(f"interior kink energy: {kink_energy:.6e}, change / internal energy {change:.1e}")
    assert change <= 1e-12
    # the fields themselves, not only their norms. Each strain is a difference of metrics or
    # curvatures of placements of size |x| ~ 12 (rotated and translated), so its round-off is
    # about 1e-16 |x| / h relative to those, not to the strain: measured (L2) 4.4e-13 of the
    # membrane strain (~ 3e-2) and 2.8e-13 of the bending strain, asserted to 1e-11
    for index, difference, name in ((0, 2, "membrane"), (1, 3, "bending")):
        ratio = np.sqrt(integral(difference, u, moved) / integral(index, u))
        print(f"{name}: |strain(u') - strain(u)| / |strain(u)| = {ratio:.2e}")
        assert ratio <= 1e-11, name
    # and the unrotated, loaded state is really strained in both ways
    assert integral(0, u) > 1e-8 * disc.reference_area()
