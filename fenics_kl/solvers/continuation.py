"""Path following for ``R(u, load) = 0`` with the load as an extra unknown.

Continuation never knows the physics (pacopy's rule): it asks the problem for ``residual``,
``jacobian``, ``load_derivative``, ``inner``, ``norm`` and vectors/matrices, nothing else.

Every corrector is one PETSc SNES solve of the augmented system in ``y = (u, load)``::

    [ R(u, load)        ]            [ K          dR/dload ]
    [ sigma c(u, load)  ] = 0,  J =  [ sigma dc/du  sigma dc/dload ]

whose linear solves never assemble ``J``: the tangent ``K`` is assembled and factorised once
per state by MUMPS LDL^T (:class:`fenics_kl.solvers.linear.Tangent`, shared with the stability
monitor, which reads the inertia from the same factorisation), and ``J z = r`` is solved by
block elimination with one step of iterative refinement (:class:`BorderedSystem`), which stays
accurate next to the singular ``K`` of a limit point; where MUMPS reports null pivots the
bordered matrix is assembled and factorised by LU instead. The first corrector iteration uses
the factorised tangent of the point the step starts from (a chord step: that factorisation
exists already for the point's tangent and inertia) when ``chord`` is set; by default the
first is Newton's, and later ones keep its factorisation while they contract the residual
fast enough (modified Newton, ``chord_contraction``). So a step typically costs two
assemblies and factorisations: its predictor's Newton step and its converged point. In
parallel the load unknown is the last global row, owned by the last rank.

Constraints ``c`` (all dimensionless, scaled by ``sigma = load_scale |dR/dload|_0`` to force
level, so one absolute tolerance serves both blocks):

* ``"spherical"``: ``(psi_u^2 |u - u_0|^2 + psi_l^2 (load - load_0)^2 - ds^2) / (2 ds)``;
* ``"cylindrical"``: the same with ``psi_l = 0`` in the constraint;
* displacement (probe) control: ``(c . (u - u_0) - ds) / u_scale`` for a given vector ``c``;
* fixed load (used to land on a target load): ``(load - target) / load_scale``.

Scaling: ``psi_l = 1 / load_scale`` and ``psi_u = 1 / u_scale`` with ``u_scale`` the norm of the
linear response to ``load_scale`` at the start (``|K_0^{-1} dR/dload| load_scale``) unless
given: the first tangent then points at 45 degrees, and the arclength is dimensionless.

Step length: ``ds`` is multiplied after each converged step by
``clip(min(desired_iterations / iterations, max_turn / (ds kappa_next)), shrink_min,
growth_max)``, where ``kappa_next`` is the curvature of the path (tangent turning angle per
unit arclength) over the step just taken, extrapolated by the square of its growth over the
step before (:func:`predicted_curvature`). Near a tight fold (a near-bifurcation, where the
critical mode does almost no work on the load) the curvature grows several-fold per step;
extrapolating it shrinks the steps in time. A failed corrector halves the step (``cutback``).

The predictor is the unit tangent (``K t_u + dR/dload t_l = 0``: ``(-K^{-1} dR/dload, 1)``
normalised, from the factorisation at the converged point), its sign fixed by a positive
scaled inner product with the chord of the step just taken, so the direction stays continuous
through limit points and sharp turns. A converged
corrector that went backwards (negative inner product of the step with the predictor) is
rejected as a failure.

Use as a generator::

    continuation = Continuation(problem, x0, load0=0.0, settings=ContinuationSettings(...))
    for point in continuation.steps():      # one PathPoint per converged step
        write_row(point)                     # e.g. path.csv as it goes
    continuation.status                      # why it stopped (a sentence)

or :func:`trace` with ``callback(point)`` returning a :class:`PathResult`. The start point
itself is yielded first (step 0).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from petsc4py import PETSc

from fenics_kl.solvers import newton
from fenics_kl.solvers.linear import Tangent


@dataclass
class ContinuationSettings:
    """Step control of :class:`Continuation` (arclength units are dimensionless)."""

    load_scale: float  # a typical load (e.g. p_cl): sets psi_l and the force scale
    ds: float = 0.01  # initial step (arclength; control increment in displacement control)
    ds_min: float = 1e-6
    ds_max: float = 0.05  # the defaults are those of a scene's [path] table (tested)
    desired_iterations: int = 5  # step control: see the module docstring
    growth_max: float = 2.0
    shrink_min: float = 0.1  # smallest factor between consecutive step lengths
    max_turn: float | None = 0.2  # radians between consecutive tangents (scaled metric)
    cutback: float = 0.5  # step factor after a failed corrector
    max_failures: int = 8  # consecutive failures before stopping
    max_steps: int = 2000
    max_iterations: int = 12  # per corrector
    tol: float = 1e-9  # converged when |F| <= tol * force scale, or
    step_tol: float = 1e-9  # when the scaled Newton correction is below step_tol
    constraint: str = "spherical"  # or "cylindrical"
    displacement_scale: float | None = None  # u_scale; default from the linear response
    direction: float = 1.0  # sign of the initial load increment
    target_load: float | None = None  # land exactly on it, then stop
    max_arclength: float | None = None
    probe: Callable[[PETSc.Vec, float], float] | None = None  # recorded per step
    probe_target: float | None = None  # stop at the first step past it
    control: PETSc.Vec | None = None  # displacement control: ds is an increment of c . u
    options_prefix: str = "continuation_"
    #: first corrector iteration with the factorised tangent of the point the step leaves
    #: (a chord step, one assembly and factorisation fewer per step). Next to a bifurcation
    #: that tangent is nearly singular and a chord step goes astray (on the elastica's buckled
    #: branch unchecked chord steps cost 36 failed increments): a chord correction longer than
    #: ``CHORD_STEP_MAX`` of the step is replaced by Newton's
    chord: bool = True
    #: later corrector iterations keep the factorised tangent while each reduces the residual
    #: by at least this factor (modified Newton: a residual costs a small fraction of a tangent
    #: assembly and factorisation), else Newton; None: Newton after the chord step
    chord_contraction: float | None = 0.2


@dataclass
class PathPoint:
    """One converged point; ``tangent`` is the scaled-unit tangent ``(t_u, t_load)`` there."""

    step: int
    x: PETSc.Vec
    load: float
    arclength: float
    tangent: tuple[PETSc.Vec, float]
    iterations: int = 0
    ds: float = 0.0
    probe: float | None = None
    failures: int = 0  # failed attempts before this step converged
    next_ds: float | None = None  # step length chosen for the increment after this point
    curvature: float = 0.0  # turning angle per unit arclength over the step that reached it
    branch: int = 0  # 0 on the primary path, 1 after a switch at a bifurcation
    #: the Newton iterations the corrector amounts to, for the step control: 2 when its chord
    #: iterations converged on one factorisation (as a Newton corrector typically needs), one
    #: more per refreshed tangent; ``iterations`` when every iteration was Newton's
    newton_iterations: int = 0


@dataclass
class PathResult:
    points: list[PathPoint] = field(default_factory=list)
    status: str = ""
    failed_increments: int = 0
    wall_time: float = 0.0

    @property
    def loads(self) -> np.ndarray:
        return np.array([p.load for p in self.points])


class _Constraint:
    """``c(u, load)`` and its gradient; ``value``/``gradient`` are collective."""

    def value(self, x: PETSc.Vec, load: float) -> float:
        raise NotImplementedError

    def gradient(self, x: PETSc.Vec, load: float, g: PETSc.Vec) -> float:
        raise NotImplementedError


class _Arclength(_Constraint):
    def __init__(self, problem, base: PathPoint, ds: float, psi_u: float, psi_l: float):
        self.problem, self.base, self.ds = problem, base, ds
        self.psi_u, self.psi_l = psi_u, psi_l
        self._du = base.x.duplicate()

    def _delta(self, x: PETSc.Vec) -> PETSc.Vec:
        x.copy(self._du)
        self._du.axpy(-1.0, self.base.x)
        return self._du

    def value(self, x, load):
        du = self._delta(x)
        dl = load - self.base.load
        squared = self.psi_u**2 * self.problem.inner(du, du) + self.psi_l**2 * dl**2
        return (squared - self.ds**2) / (2 * self.ds)

    def gradient(self, x, load, g):
        self._delta(x).copy(g)
        g.scale(self.psi_u**2 / self.ds)
        return self.psi_l**2 * (load - self.base.load) / self.ds


class _DisplacementControl(_Constraint):
    def __init__(self, problem, base: PathPoint, ds: float, control: PETSc.Vec, u_scale: float):
        self.problem, self.base, self.ds, self.c, self.u_scale = problem, base, ds, control, u_scale
        self.c0 = problem.inner(control, base.x)

    def value(self, x, load):
        return (self.problem.inner(self.c, x) - self.c0 - self.ds) / self.u_scale

    def gradient(self, x, load, g):
        self.c.copy(g)
        g.scale(1.0 / self.u_scale)
        return 0.0


class _FixedLoad(_Constraint):
    def __init__(self, target: float, load_scale: float):
        self.target, self.load_scale = target, load_scale

    def value(self, x, load):
        return (load - self.target) / self.load_scale

    def gradient(self, x, load, g):
        g.set(0.0)
        return 1.0 / self.load_scale


class BorderedSystem:
    """The augmented unknown ``y = (u, load)`` (load on the last rank) and the solve of the
    bordered system ``[[K, q], [sigma g^T, sigma gamma]] z = r`` on the factorised tangent.

    :meth:`linearise` takes ``K``, ``q = dR/dload`` and ``b = K^{-1} q`` at a state (one
    assembly and one LDL^T factorisation, shared through the :class:`Tangent`); :meth:`solve`
    is block elimination (``K a = r_u``, ``z_l = (r_l - sigma g.a) / (sigma (gamma - g.b))``,
    ``z_u = a - b z_l``) followed by one step of iterative refinement on the bordered residual,
    which restores the accuracy block elimination loses when ``K`` is nearly singular (at and
    near limit points; Govaerts & Pryce 1993). Where the refined residual is still not small,
    or MUMPS found null pivots, the bordered matrix itself is assembled and factorised by LU
    (:class:`BorderedMatrix`): exact at a singular ``K`` too.
    """

    #: relative residual of a refined block-elimination solve above which the bordered LU
    #: solves instead
    REFINED_RTOL = 1e-10

    def __init__(self, problem, tangent: Tangent):
        self.problem, self.tangent = problem, tangent
        self.comm = problem.comm
        self.q = problem.create_vector()  # dR/dload
        self.b = problem.create_vector()  # K^{-1} q
        self.g = problem.create_vector()  # dc/du
        self.x = problem.create_vector()
        self.r = problem.create_vector()
        self._u = [problem.create_vector() for _ in range(4)]  # work vectors
        rank, size = self.comm.rank, self.comm.size
        self.on_last = rank == size - 1
        self.n_local = self.q.getLocalSize()
        self.N = self.q.getSize()
        self.local = self.n_local + (1 if self.on_last else 0)
        self.y = PETSc.Vec().createMPI((self.local, self.N + 1), comm=self.comm)
        self.sigma, self.row_load = 1.0, 0.0
        self._matrix: BorderedMatrix | None = None
        self.fallbacks = 0  # solves done by the bordered LU

    # -- (u, load) <-> y ------------------------------------------------------------
    def split(self, y: PETSc.Vec, out: PETSc.Vec | None = None) -> tuple[PETSc.Vec, float]:
        out = self.x if out is None else out
        array = y.getArray(readonly=True)
        out.setArray(array[: self.n_local])
        load = float(array[self.n_local]) if self.on_last else 0.0
        return out, self.comm.bcast(load, root=self.comm.size - 1)

    def join(self, x: PETSc.Vec, load: float, y: PETSc.Vec) -> None:
        array = np.array(x.getArray(readonly=True))
        if self.on_last:
            array = np.append(array, load)
        y.setArray(array)

    # -- the linear system ------------------------------------------------------------
    def linearise(self, x: PETSc.Vec, load: float) -> None:
        """``K``, ``q`` and ``b = K^{-1} q`` at ``(x, load)``."""
        self.tangent.at(x, load)
        self.problem.load_derivative(x, load, self.q)
        self.tangent.solve(self.q, self.b)

    def set_row(self, sigma: float, row_u: PETSc.Vec, row_load: float) -> None:
        """The constraint row ``sigma (row_u, row_load)`` of the bordered matrix."""
        if row_u is not self.g:
            row_u.copy(self.g)
        self.sigma, self.row_load = sigma, row_load

    def _eliminate(self, r_u: PETSc.Vec, r_l: float, z_u: PETSc.Vec) -> float:
        inner = self.problem.inner
        self.tangent.solve(r_u, z_u)
        denominator = self.sigma * (self.row_load - inner(self.g, self.b))
        z_l = (r_l - self.sigma * inner(self.g, z_u)) / denominator
        z_u.axpy(-z_l, self.b)
        return z_l

    def _residual(self, r_u, r_l, z_u, z_l, e_u) -> float:
        """``e = r - J z``; returns ``e_l``."""
        self.tangent.K.mult(z_u, e_u)
        e_u.aypx(-1.0, r_u)
        e_u.axpy(-z_l, self.q)
        return r_l - self.sigma * (self.problem.inner(self.g, z_u) + self.row_load * z_l)

    def solve(self, r: PETSc.Vec, z: PETSc.Vec) -> None:
        """``z = J^{-1} r`` for the linearised bordered system (see the class docstring)."""
        r_u, r_l = self.split(r, self._u[0])
        z_u, e_u, d_u = self._u[1:]
        z_l = 0.0
        if self.tangent.null_pivots() == 0:
            z_l = self._eliminate(r_u, r_l, z_u)
            e_l = self._residual(r_u, r_l, z_u, z_l, e_u)
            z_l += self._eliminate(e_u, e_l, d_u)
            z_u.axpy(1.0, d_u)
            e_l = self._residual(r_u, r_l, z_u, z_l, e_u)
            size = math.hypot(self.problem.norm(r_u), r_l)
            error = math.hypot(self.problem.norm(e_u), e_l)
            if math.isfinite(error) and error <= self.REFINED_RTOL * size:
                self.join(z_u, z_l, z)
                return
        self.fallbacks += 1
        if self._matrix is None:
            self._matrix = BorderedMatrix(self)
        self._matrix.solve(r, z)

    def tangent_direction(self) -> tuple[PETSc.Vec, float]:
        """``(-b, 1)``: the null vector of ``[K, q]`` at the linearised state (not scaled)."""
        t_u = self.b.copy()
        t_u.scale(-1.0)
        return t_u, 1.0


class BorderedMatrix:
    """The bordered matrix assembled as one AIJ matrix and factorised by MUMPS LU: the
    fallback of :meth:`BorderedSystem.solve` next to a singular tangent."""

    def __init__(self, system: BorderedSystem):
        self.system = system
        s = system
        self.rstart, self.rend = s.q.getOwnershipRange()
        indptr, indices, _ = s.tangent.K.getValuesCSR()
        astart, aend = self.rstart, self.rend + (1 if s.on_last else 0)
        inside = np.concatenate([[0], np.cumsum((indices >= astart) & (indices < aend))])
        counts = np.diff(indptr)
        d_nnz = (inside[indptr[1:]] - inside[indptr[:-1]]).astype(PETSc.IntType)
        o_nnz = (counts - d_nnz).astype(PETSc.IntType)
        if s.on_last:  # border column in the diagonal block; the dense constraint row
            d_nnz = np.append(d_nnz + 1, s.local)
            o_nnz = np.append(o_nnz, s.N + 1 - s.local)
        else:
            o_nnz = o_nnz + 1
        A = PETSc.Mat().create(comm=s.comm)
        A.setSizes(((s.local, s.N + 1), (s.local, s.N + 1)))
        A.setType(PETSc.Mat.Type.AIJ)
        A.setPreallocationNNZ((d_nnz.astype(PETSc.IntType), o_nnz.astype(PETSc.IntType)))
        A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        A.setUp()
        self.A = A
        self.ksp = PETSc.KSP().create(s.comm)
        self.ksp.setOptionsPrefix("bordered_")
        newton.lu_mumps(self.ksp)
        self.ksp.setFromOptions()

    def solve(self, r: PETSc.Vec, z: PETSc.Vec) -> None:
        """Fill ``[[K, q], [sigma g^T, sigma gamma]]`` from the system's state; LU solve."""
        s, A = self.system, self.A
        A.zeroEntries()
        indptr, indices, values = s.tangent.K.getValuesCSR()
        rows = np.arange(self.rstart, self.rend, dtype=PETSc.IntType)
        for i, row in enumerate(rows):  # a Python loop: only on the rare fallback
            begin, end = indptr[i], indptr[i + 1]
            A.setValues(row, indices[begin:end], values[begin:end])
        A.setValues(rows, [s.N], s.q.getArray(readonly=True))
        A.setValues([s.N], rows, s.sigma * s.g.getArray(readonly=True))
        if s.on_last:
            A.setValue(s.N, s.N, s.sigma * s.row_load)
        A.assemble()
        self.ksp.setOperators(A)
        self.ksp.solve(r, z)


class _ShellJacobian:
    """``J`` of the augmented system as a PETSc shell matrix (``mult`` only)."""

    def __init__(self, system: BorderedSystem):
        self.system = system
        self.z_u, self.y_u = system.q.duplicate(), system.q.duplicate()

    def mult(self, mat, z, out):
        s, y_u = self.system, self.y_u
        z_u, z_l = s.split(z, self.z_u)
        s.tangent.K.mult(z_u, y_u)
        y_u.axpy(z_l, s.q)
        s.join(y_u, s.sigma * (s.problem.inner(s.g, z_u) + s.row_load * z_l), out)


class _BorderedSolve:
    """The preconditioner of the corrector's ``preonly`` KSP: the exact bordered solve.

    ``check(z)``, when set (a chord step), says whether the correction ``z`` is acceptable;
    if not, ``fallback()`` linearises at the current iterate and the solve is repeated
    (a Newton step instead)."""

    def __init__(self, system: BorderedSystem):
        self.system = system
        self.check: Callable[[PETSc.Vec], bool] | None = None
        self.fallback: Callable[[], None] | None = None

    def apply(self, pc, r, z):
        self.system.solve(r, z)
        if self.check is not None and not self.check(z):
            self.fallback()
            self.system.solve(r, z)
        self.check = None


class Continuation:
    """Arclength (or displacement-controlled) continuation; see the module docstring."""

    def __init__(self, problem, x0: PETSc.Vec, load0: float, settings: ContinuationSettings,
                 tangent: Tangent | None = None):
        """``tangent``: a :class:`Tangent` of ``problem`` to share (e.g. with a stability
        monitor, which then reads the inertia of the factorisation the path computed)."""
        self.problem = problem
        self.settings = settings
        self.tangent = tangent if tangent is not None else Tangent(
            problem, settings.options_prefix + "tangent_")
        self.system = BorderedSystem(problem, self.tangent)
        self.status = "not started"
        self.failed_increments = 0
        #: (step it started from, step length, reason) per failed increment
        self.failure_log: list[tuple[int, float, str]] = []
        #: (step it started from, step length, chord turn) per step rejected and halved
        #: because its chord turned more than ``max_turn`` from the tangents at its ends
        self.rejected_steps: list[tuple[int, float, float]] = []
        self.last_reason = ""
        s = settings
        self.psi_l = 1.0 / s.load_scale
        system = self.system
        x = x0.copy()
        system.linearise(x, load0)
        self.force_scale = s.load_scale * problem.norm(system.q)
        if self.force_scale == 0.0:
            raise ValueError("dR/dload is zero at the start: nothing drives the path")
        # linear response t_u = -K^{-1} q per unit load -> u_scale
        self.u_scale = 1.0
        self.psi_u = 1.0
        t_u, t_l = system.tangent_direction()
        linear = problem.norm(t_u) / abs(t_l) * s.load_scale
        self.u_scale = s.displacement_scale or (linear if linear > 0 else 1.0)
        self.psi_u = 1.0 / self.u_scale
        direction = s.direction
        if s.control is not None:  # orient so that the control grows like ds
            direction = math.copysign(1.0, s.ds * problem.inner(s.control, t_u))
        t_u.scale(direction)
        tangent = self._normalise(t_u, direction * t_l)
        probe = s.probe(x, load0) if s.probe else None
        self.start = PathPoint(0, x, load0, 0.0, tangent, probe=probe)
        self._snes = self._create_snes()
        self._constraint: _Constraint | None = None
        self._chord: tuple[PETSc.Vec, float] | None = None  # see ContinuationSettings.chord
        self._fnorms: list[float] = []  # residual norms of the corrector being solved
        self._refreshes = 0  # tangents refreshed (Newton steps) in the corrector being solved
        self._newton_only = False  # the corrector being solved uses Newton steps only

    # -- linear algebra ---------------------------------------------------------------
    def _normalise(self, t_u: PETSc.Vec, t_l: float) -> tuple[PETSc.Vec, float]:
        length = math.sqrt(self.scaled_inner((t_u, t_l), (t_u, t_l)))
        t_u.scale(1.0 / length)
        return t_u, t_l / length

    def scaled_inner(self, a: tuple[PETSc.Vec, float], b: tuple[PETSc.Vec, float]) -> float:
        """``psi_u^2 a_u . b_u + psi_l^2 a_l b_l``."""
        return self.psi_u**2 * self.problem.inner(a[0], b[0]) + self.psi_l**2 * a[1] * b[1]

    def chord_turn(self, a: PathPoint, b: PathPoint) -> float:
        """Largest angle (scaled metric) between the chord from ``a`` to ``b`` and the unit
        tangents at its ends: about half the tangents' turning on a smooth arc."""
        chord = b.x.copy()
        chord.axpy(-1.0, a.x)
        secant = (chord, b.load - a.load)
        length = math.sqrt(self.scaled_inner(secant, secant))
        if length == 0.0:
            return 0.0
        cosines = [self.scaled_inner(secant, t) / length for t in (a.tangent, b.tangent)]
        return max(math.acos(min(1.0, max(-1.0, c))) for c in cosines)

    def curvature(self, a: PathPoint, b: PathPoint) -> float:
        """Turning angle between the tangents at ``a`` and ``b`` per unit (scaled) arclength."""
        cosine = self.scaled_inner(a.tangent, b.tangent)
        return math.acos(min(1.0, max(-1.0, cosine))) / abs(b.ds)

    def tangent_at(
        self, x: PETSc.Vec, load: float, previous: tuple[PETSc.Vec, float]
    ) -> tuple[PETSc.Vec, float]:
        """Unit tangent at ``(x, load)`` with a positive scaled inner product with ``previous``.

        The tangent is the null vector ``(-K^{-1} q, 1)`` of ``[K, q]``, from the
        factorisation of ``K`` at the state (shared with the stability monitor). Where MUMPS
        finds ``K`` singular, the bordered system with ``previous`` (any scale) as its last
        row is solved instead: ``[[K, q], [previous]] t = (0, 1)``.
        """
        system = self.system
        system.linearise(x, load)
        if self.tangent.null_pivots() == 0:
            t_u, t_l = system.tangent_direction()
        else:
            row_u = previous[0].copy()
            row_u.scale(self.psi_u**2)
            system.set_row(1.0, row_u, self.psi_l**2 * previous[1])
            rhs = system.y.duplicate()
            rhs.set(0.0)
            if system.on_last:
                rhs.setValue(system.N, 1.0)
            rhs.assemble()
            t = system.y.duplicate()
            system.solve(rhs, t)
            t_x, t_l = system.split(t)
            t_u = t_x.copy()
        t_u, t_l = self._normalise(t_u, t_l)
        if self.scaled_inner((t_u, t_l), previous) < 0:
            t_u.scale(-1.0)
            t_l = -t_l
        return t_u, t_l

    # -- corrector --------------------------------------------------------------------
    def _create_snes(self) -> PETSc.SNES:
        system, problem = self.system, self.problem
        s = self.settings
        sigma = self.force_scale
        f = system.y.duplicate()

        def residual(snes, y, out):
            x, load = system.split(y)
            problem.residual(x, load, system.r)
            value = sigma * self._constraint.value(x, load)
            array = np.array(system.r.getArray(readonly=True))
            if system.on_last:
                array = np.append(array, value)
            if not np.all(np.isfinite(array)):
                array[:] = np.nan  # SNES diverges at once (DIVERGED_FNORM_NAN)
            out.setArray(array)

        def jacobian(snes, y, J, P):
            x, load = system.split(y)
            it, norms = snes.getIterationNumber(), self._fnorms
            if self._newton_only:
                system.linearise(x, load)
                self._refreshes += 1
            elif it == 0 and self._chord is not None:
                # the predictor's first correction with the tangent of the point it left,
                # factorised already (for its tangent and inertia): a chord step, unless it
                # comes out larger than CHORD_STEP_MAX of the step (next to a nearly singular
                # tangent, e.g. a bifurcation, it goes astray): then Newton's at the predictor
                system.linearise(*self._chord)
                x_it, load_it = x.copy(), load
                limit = CHORD_STEP_MAX * abs(self._step)

                def small(z, system=system):
                    du, dl = system.split(z, system.r)
                    return math.sqrt(self.scaled_inner((du, dl), (du, dl))) <= limit

                def newton_instead():
                    system.linearise(x_it, load_it)
                    self._constraint.gradient(x_it, load_it, system.g)  # the row is unchanged
                    self._refreshes += 1

                self._bordered_solve.check, self._bordered_solve.fallback = small, newton_instead
            elif not (s.chord_contraction is not None and it > 0 and len(norms) > 1
                      and norms[-1] <= s.chord_contraction * norms[-2]):
                system.linearise(x, load)  # Newton; else the chord steps contract: keep K
                self._refreshes += 1
            row_load = self._constraint.gradient(x, load, system.g)
            system.set_row(sigma, system.g, row_load)

        atol = s.tol * sigma
        reasons = PETSc.SNES.ConvergedReason

        def converged(snes, it, norms):
            # |F| <= tol sigma, or a scaled Newton correction below step_tol: the residual
            # floor grows with the stresses, the correction measures the error directly
            fnorm = norms[2]
            self._fnorms.append(fnorm)
            if not math.isfinite(fnorm):
                return reasons.DIVERGED_FNORM_NAN
            if fnorm <= atol:
                return reasons.CONVERGED_FNORM_ABS
            if it > 0:
                du, dl = system.split(snes.getSolutionUpdate())
                if math.sqrt(self.scaled_inner((du, dl), (du, dl))) <= s.step_tol:
                    return reasons.CONVERGED_SNORM_RELATIVE
            if it >= snes.getTolerances()[3]:
                return reasons.DIVERGED_MAX_IT
            return reasons.ITERATING

        snes = PETSc.SNES().create(problem.comm)
        snes.setFunction(residual, f)
        sizes = ((system.local, system.N + 1), (system.local, system.N + 1))
        J = PETSc.Mat().createPython(sizes, context=_ShellJacobian(system), comm=problem.comm)
        J.setUp()
        snes.setJacobian(jacobian, J, J)
        newton.configure_snes(snes, s.options_prefix, atol, 0.0, 0.0, s.max_iterations,
                              linear="bordered")
        ksp = snes.getKSP()
        ksp.setType(PETSc.KSP.Type.PREONLY)
        ksp.getPC().setType(PETSc.PC.Type.PYTHON)
        self._bordered_solve = _BorderedSolve(system)
        ksp.getPC().setPythonContext(self._bordered_solve)
        snes.setConvergenceTest(converged)
        return snes

    def _solve_corrector(
        self, constraint: _Constraint, x: PETSc.Vec, load: float, base: PathPoint | None = None,
        ds: float = 0.0, retry: bool = True,
    ) -> tuple[bool, int, PETSc.Vec, float, str]:
        """SNES on the augmented system from the guess ``(x, load)``. A corrector that ran
        out of iterations with chord steps (``chord``, ``chord_contraction``) is solved again
        from the same guess by Newton's method before it counts as failed (unless not
        ``retry``)."""
        s = self.settings
        newton_only = base is None and s.chord_contraction is None
        while True:
            self._constraint = constraint
            self._chord = (base.x, base.load) if s.chord and base is not None else None
            self._step = ds
            self._fnorms = []
            self._refreshes = 0
            self._newton_only = newton_only
            system = self.system
            y = system.y.duplicate()
            system.join(x, load, y)
            try:
                self._snes.solve(None, y)
            except PETSc.Error as error:  # e.g. a MUMPS failure in the factorisation
                return False, self._snes.getIterationNumber(), x, load, f"PETSc error {error}"
            reason = self._snes.getConvergedReason()
            if newton_only or not retry or reason != PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT:
                break
            newton_only, base = True, None  # the retry: Newton from the predictor
        x_new, load_new = system.split(y)
        return (
            reason > 0,
            self._snes.getIterationNumber(),
            x_new.copy(),
            load_new,
            newton.SNES_REASONS.get(reason, str(reason)),
        )

    def correct(self, base: PathPoint, ds: float, chord: bool = True) -> PathPoint | None:
        """Predictor along ``base.tangent`` with step ``ds`` and corrector; None on failure.
        ``chord = False``: no chord first iteration (:attr:`ContinuationSettings.chord`).

        The new point's tangent is computed, oriented along the chord from ``base``. A corrector
        that converged behind the predictor direction counts as a failure.
        """
        s = self.settings
        t_u, t_l = base.tangent
        if s.control is not None:
            slope = self.problem.inner(s.control, t_u)
            if slope == 0.0:
                return None
            factor = ds / slope
        elif s.constraint == "cylindrical":
            # step measured in displacement only: stretch the predictor accordingly
            factor = ds / max(self.psi_u * self.problem.norm(t_u), 1e-300)
        else:
            factor = ds
        x = base.x.copy()
        x.axpy(factor, t_u)
        load = base.load + factor * t_l
        return self._finish(base, self._step_constraint(base, ds), x, load, ds, chord)

    def correct_between(
        self, base: PathPoint, a: tuple[PathPoint, float], b: tuple[PathPoint, float], ds: float
    ) -> PathPoint | None:
        """The point at (scaled) distance ``ds`` from ``base`` between the converged points
        ``a`` and ``b`` of one step from ``base``, each given with its distance from ``base``.

        The predictor is the cubic Hermite interpolant of the path through ``a`` and ``b``
        (their states and unit tangents), so its error is of fourth order in their distance:
        inside the bracket of a critical point, where the tangent is nearly singular and a
        predictor along ``base``'s tangent strays (and Newton's method with it), the corrector
        starts next to the path and converges in a few iterations, or fails at once (no
        Newton retry: the caller has other points to try).
        """
        (point_a, s_a), (point_b, s_b) = a, b
        chord = point_b.x.copy()
        chord.axpy(-1.0, point_a.x)
        secant = (chord, point_b.load - point_a.load)
        h = math.sqrt(self.scaled_inner(secant, secant))
        t = (ds - s_a) / (s_b - s_a)
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
        x = point_a.x.copy()
        x.scale(h00)
        x.axpy(h01, point_b.x)
        x.axpy(h10 * h, point_a.tangent[0])
        x.axpy(h11 * h, point_b.tangent[0])
        load = (h00 * point_a.load + h01 * point_b.load
                + h * (h10 * point_a.tangent[1] + h11 * point_b.tangent[1]))
        return self._finish(base, self._step_constraint(base, ds), x, load, ds, chord=False,
                            retry=False)

    def _step_constraint(self, base: PathPoint, ds: float) -> _Constraint:
        """The constraint of a step of length ``ds`` from ``base`` (module docstring)."""
        s = self.settings
        if s.control is not None:
            return _DisplacementControl(self.problem, base, ds, s.control, self.u_scale)
        psi_l = 0.0 if s.constraint == "cylindrical" else self.psi_l
        return _Arclength(self.problem, base, ds, self.psi_u, psi_l)

    def _finish(
        self, base: PathPoint, constraint: _Constraint, x: PETSc.Vec, load: float, ds: float,
        chord: bool = True, retry: bool = True,
    ) -> PathPoint | None:
        ok, iterations, x_new, load_new, self.last_reason = self._solve_corrector(
            constraint, x, load, base if chord else None, ds, retry
        )
        if not ok:
            return None
        step = x_new.copy()
        step.axpy(-1.0, base.x)
        secant = (step, load_new - base.load)
        if self.scaled_inner(secant, base.tangent) <= 0.0:
            self.last_reason = "corrector converged backwards along the path"
            return None
        chord = math.sqrt(self.scaled_inner(secant, secant))
        # the tangent is oriented by the chord, not the previous tangent: robust through
        # sharp turns
        refreshes = self._refreshes  # before tangent_at
        newton_iterations = iterations if self.settings.chord_contraction is None else min(
            iterations, 2 + refreshes)
        tangent = self.tangent_at(x_new, load_new, secant)
        s = self.settings
        probe = s.probe(x_new, load_new) if s.probe else None
        return PathPoint(
            base.step + 1, x_new, load_new, base.arclength + chord, tangent, iterations, ds, probe,
            branch=base.branch, newton_iterations=newton_iterations,
        )

    def branch_start(self, point: PathPoint, mode: PETSc.Vec, ds: float,
                     attempts: int = 4) -> PathPoint | None:
        """First point of the secondary path through the bifurcation ``point``.

        Predictor ``point + ds phi`` along the critical mode ``phi`` (scaled to unit length,
        at fixed load), corrector on the sphere of radius ``ds`` about ``point``: the primary
        path crosses that sphere about ``sqrt(2) ds`` away from the predictor, the secondary
        one (tangent to ``phi`` at a symmetric bifurcation) close to it. A corrector that
        lands back on the primary path (its chord mostly along the primary tangent) or fails
        is retried with half the step. None if every attempt fails.
        """
        phi = mode.copy()
        phi.scale(1.0 / (self.psi_u * self.problem.norm(phi)))
        base = PathPoint(point.step, point.x, point.load, point.arclength, (phi, 0.0),
                         branch=point.branch + 1)
        for _ in range(attempts):
            new = self.correct(base, ds, chord=False)  # the tangent at base is singular
            if new is not None:
                chord = new.x.copy()
                chord.axpy(-1.0, point.x)
                secant = (chord, new.load - point.load)
                along_mode = self.scaled_inner(secant, base.tangent)
                along_path = self.scaled_inner(secant, point.tangent)
                if abs(along_mode) > abs(along_path):
                    new.next_ds = ds
                    return new
                self.last_reason = "branch switch returned to the primary path"
            ds *= self.settings.cutback
        return None

    def land_on_load(self, base: PathPoint, target: float) -> PathPoint | None:
        """Corrector at the fixed load ``target`` from ``base`` (predictor along its tangent)."""
        t_u, t_l = base.tangent
        factor = (target - base.load) / t_l if t_l != 0.0 else 0.0
        x = base.x.copy()
        x.axpy(factor, t_u)
        constraint = _FixedLoad(target, self.settings.load_scale)
        return self._finish(base, constraint, x, target, factor)

    # -- the path ---------------------------------------------------------------------
    def steps(self, resume: PathPoint | None = None) -> Iterator[PathPoint]:
        """Yield the start point, then every converged step; ``self.status`` says why it ended.

        ``resume``: a point of an earlier run of the same problem and settings (with its
        ``next_ds``); the path continues from it, exactly as the uninterrupted run would, and
        the point itself is not yielded again.
        """
        s = self.settings
        if resume is None:
            point = self.start
            point.next_ds = s.ds
            yield point
            ds = s.ds
        else:
            point, ds = resume, resume.next_ds
        failures = 0
        self.status = f"reached max_steps = {s.max_steps}"
        while point.step < s.max_steps:
            new = self.correct(point, ds)
            if new is None:
                failures += 1
                self.failed_increments += 1
                self.failure_log.append((point.step, ds, self.last_reason))
                ds *= s.cutback
                if failures > s.max_failures or abs(ds) < s.ds_min:
                    limit = (f"max_failures = {s.max_failures} reached" if failures > s.max_failures
                             else f"the step length {abs(ds):.3g} fell below ds_min = "
                                  f"{s.ds_min:.3g}")
                    self.status = (
                        f"stopped after {failures} consecutive failed increments at load "
                        f"{point.load:.6g} (step {point.step}): {limit}; last reason: "
                        f"{self.last_reason}"
                    )
                    return
                continue
            new.failures = failures
            turn = self.chord_turn(point, new)
            if s.max_turn is not None and turn > s.max_turn and abs(ds) * s.cutback >= s.ds_min:
                # the chord left the tangents at its ends by more than a whole step's allowed
                # turn: the corrector jumped across a sharp turn (e.g. a pair of limit points
                # hidden inside the step, the inertia equal at both ends); halve and retry
                self.rejected_steps.append((point.step, ds, turn))
                ds *= s.cutback
                continue
            if s.target_load is not None and (new.load - s.target_load) * (
                point.load - s.target_load
            ) <= 0.0 and new.load != point.load:
                landed = self.land_on_load(point, s.target_load)
                if landed is not None:
                    new = landed
                    new.failures = failures
                    yield new
                    self.status = f"reached target load {s.target_load:.6g}"
                    return
            # the next step length, chosen now and kept on the point so that a resumed run
            # continues exactly as this one
            factor = s.desired_iterations / max(new.newton_iterations or new.iterations, 1)
            new.curvature = self.curvature(point, new)
            if s.max_turn is not None and new.curvature > 0.0:
                # the path bends: shorten so that the next turn stays below max_turn, with
                # the curvature extrapolated when it grows (a sharp fold coming up)
                factor = min(factor, s.max_turn / (abs(new.ds) * predicted_curvature(point, new)))
            factor = min(s.growth_max, max(s.shrink_min, factor))
            sign = 1.0 if ds > 0 else -1.0
            ds = sign * min(s.ds_max, max(s.ds_min, abs(ds) * factor))
            new.next_ds = ds
            yield new
            failures = 0
            previous, point = point, new
            if (
                s.probe_target is not None
                and new.probe is not None
                and (new.probe - s.probe_target) * (previous.probe - s.probe_target) <= 0.0
            ):
                self.status = f"probe passed its target {s.probe_target:.6g}"
                return
            if s.max_arclength is not None and new.arclength >= s.max_arclength:
                self.status = f"reached arclength {new.arclength:.6g}"
                return


#: a chord step (``ContinuationSettings.chord``) longer than this fraction of the step length
#: (scaled) is replaced by a Newton step at the predictor
CHORD_STEP_MAX = 0.25

#: largest factor by which the path curvature is extrapolated from one step to the next
CURVATURE_GROWTH_MAX = 10.0


def predicted_curvature(previous: PathPoint, point: PathPoint) -> float:
    """Curvature expected over the step after ``point``: its own, times the square of its
    growth over the last step (``previous`` to ``point``) when it grows, at most
    ``CURVATURE_GROWTH_MAX`` times. Approaching a tight fold the curvature grows
    geometrically, and faster and faster: squaring the observed growth shrinks the steps
    before a corrector fails rather than after; on a smooth stretch the growth is ~1 and costs
    nothing."""
    growth = point.curvature / previous.curvature if previous.curvature > 0.0 else 1.0
    return point.curvature * min(max(growth, 1.0) ** 2, CURVATURE_GROWTH_MAX)


def trace(
    problem,
    x0: PETSc.Vec,
    load0: float,
    settings: ContinuationSettings,
    callback: Callable[[PathPoint], None] | None = None,
) -> PathResult:
    """Run :meth:`Continuation.steps` to the end, calling ``callback(point)`` per point."""
    start = time.perf_counter()
    continuation = Continuation(problem, x0, load0, settings)
    result = PathResult()
    for point in continuation.steps():
        result.points.append(point)
        if callback is not None:
            callback(point)
    result.status = continuation.status
    result.failed_increments = continuation.failed_increments
    result.wall_time = time.perf_counter() - start
    return result
