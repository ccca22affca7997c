"""Linearised buckling on the problem protocol: ``(K_0 + mu K_G) phi = 0`` (SLEPc).

Only the problem protocol is used (``jacobian``, ``load_derivative``, vectors, matrices).

The choice made here (the standard linearised prebuckling analysis):

1. ``K_0 = K(0, 0)``, the tangent of the unloaded reference state;
2. the *linear prestress state* of a reference load ``P_ref`` (physical units):
   ``u_ref = -P_ref K_0^{-1} dR/dload`` (one linear solve; boundary-layer bending of the
   prebuckling state, e.g. the restrained Poisson expansion at clamped ends, is included);
3. the geometric stiffness as the symmetric difference of tangents at ``+-(u_ref, P_ref)``::

       K_G = [K(u_ref, P_ref) - K(-u_ref, -P_ref)] / 2 = P_ref dK/dP|_0 + O(P_ref^3)

   i.e. the initial-stress matrix plus the initial-displacement terms linear in the load (and
   the load stiffness of follower loads). The even terms (``P_ref^2``, the quadratic part of
   the initial-displacement matrix) cancel exactly, so the eigenvalues do not depend on
   ``P_ref`` to ``O(P_ref^2)``; ``K_G`` has zero rows and columns on Dirichlet dofs (the
   identity rows cancel);
4. ``(K_0 + mu K_G) phi = 0`` solved as the generalised Hermitian problem
   ``(-K_G) phi = (1/mu) K_0 phi`` (``K_0`` symmetric positive definite, ``K_G`` indefinite),
   largest real ``1/mu`` first, with the ``K_0`` solves by MUMPS Cholesky: the smallest
   positive multipliers ``mu`` are the critical loads ``mu P_ref`` in units of the load.

Negative ``mu`` (buckling under the reversed load) are reported separately when asked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from petsc4py import PETSc

from fenics_kl.solvers.newton import lu_mumps
from fenics_kl.solvers.protocol import Problem
from fenics_kl.solvers.stability import converged_pairs, generalized_eps


@dataclass
class BucklingResult:
    """Critical loads (``mu P_ref``, ascending) and their modes."""

    reference_load: float
    multipliers: np.ndarray  # mu, smallest positive first
    modes: list[PETSc.Vec] = field(default_factory=list)
    prestress: PETSc.Vec | None = None  # u_ref
    converged: int = 0

    @property
    def critical_loads(self) -> np.ndarray:
        return self.multipliers * self.reference_load


def prestress_state(problem: Problem, reference_load: float,
                    K0: PETSc.Mat | None = None) -> PETSc.Vec:
    """``u_ref = -P_ref K_0^{-1} dR/dload`` at the reference state."""
    zero = problem.create_vector()
    zero.set(0.0)
    if K0 is None:
        K0 = problem.create_matrix()
        problem.jacobian(zero, 0.0, K0)
    f = problem.create_vector()
    problem.load_derivative(zero, 0.0, f)
    ksp = PETSc.KSP().create(K0.getComm())
    ksp.setOptionsPrefix("buckling_prestress_")
    ksp.setOperators(K0)
    lu_mumps(ksp, PETSc.PC.Type.CHOLESKY)
    ksp.setFromOptions()
    u = problem.create_vector()
    ksp.solve(f, u)
    ksp.destroy()
    u.scale(-reference_load)
    u.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    return u


def geometric_stiffness(problem: Problem, u_ref: PETSc.Vec, reference_load: float) -> PETSc.Mat:
    """``K_G = [K(u_ref, P_ref) - K(-u_ref, -P_ref)] / 2``."""
    Kp = problem.create_matrix()
    problem.jacobian(u_ref, reference_load, Kp)
    minus = u_ref.copy()
    minus.scale(-1.0)
    Km = problem.create_matrix()
    problem.jacobian(minus, -reference_load, Km)
    Kp.axpy(-1.0, Km, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
    Kp.scale(0.5)
    Km.destroy()
    return Kp


def linearised_buckling(
    problem: Problem,
    reference_load: float,
    nev: int = 3,
    tol: float = 1e-10,
    options_prefix: str = "buckling_eps_",
) -> BucklingResult:
    """The ``nev`` smallest positive critical-load multipliers ``mu`` at ``reference_load``.

    ``reference_load`` (physical units, non-zero) sets the prestress; the result's
    ``critical_loads`` are ``mu * reference_load``.
    """
    from slepc4py import SLEPc

    if reference_load == 0.0:
        raise ValueError("linearised buckling needs a non-zero reference load")
    zero = problem.create_vector()
    zero.set(0.0)
    K0 = problem.create_matrix()
    problem.jacobian(zero, 0.0, K0)
    K0.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    u_ref = prestress_state(problem, reference_load, K0)
    KG = geometric_stiffness(problem, u_ref, reference_load)
    KG.scale(-1.0)  # A = -K_G: eigenvalues 1/mu
    KG.setOption(PETSc.Mat.Option.SYMMETRIC, True)

    nev = min(nev, K0.getSize()[0])
    eps = generalized_eps(KG, K0, nev, options_prefix, extra_vectors=20)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.LARGEST_REAL)
    eps.setTolerances(tol, 2000)
    lu_mumps(eps.getST().getKSP(), PETSc.PC.Type.CHOLESKY)
    eps.setFromOptions()
    eps.solve()
    converged = eps.getConverged()
    pairs = zip(*converged_pairs(eps, K0, converged), strict=True)
    sigma, modes = [], []
    for value, mode in pairs:
        if value > 0.0:
            sigma.append(value)
            modes.append(mode)
    eps.destroy()
    order = np.argsort(sigma)[::-1][:nev]
    multipliers = 1.0 / np.asarray(sigma)[order] if len(order) else np.zeros(0)
    KG.destroy()
    K0.destroy()
    return BucklingResult(reference_load, multipliers, [modes[i] for i in order], u_ref,
                          converged)
