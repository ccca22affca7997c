"""C0 interior-penalty treatment of the C1 requirement (Kirchhoff–Love, Remark 4).

The displacement is only C0, so the bending strain of the true surface carries a concentrated
part ``c delta_E`` on every edge, ``c`` the kink (:func:`fenics_kl.kinematics.kink_angle`)
relative to the reference kink. Expanding ``1/2 int M : kappa`` and replacing the unbounded
``delta^2`` part by a penalty gives, per edge (symmetric interior penalty, written as energy so
UFL's derivative gives the consistent tangent):

    int_E  {M_nu nu} c  +  alpha D / (2 h_E) c^2  dl

Clamped edges use the same term against the prescribed (reference) conormal, symmetry edges
against the mirror image of the shell (Nitsche). ``alpha`` is the dimensionless penalty
constant (``[solver] penalty``, default 8).
"""

from __future__ import annotations

from collections.abc import Sequence

import ufl
from dolfinx import fem

from fenics_kl import kinematics
from fenics_kl.constitutive import Material, resultant
from fenics_kl.discretisation import EdgeSet, ShellDiscretisation
from fenics_kl.forms import sum_forms
from fenics_kl.terms.elastic import reference_frame, strains


def _side_quantities(disc: ShellDiscretisation, u, at, material: Material, nonlinear: bool):
    """Cell-level expressions, restricted later: the normal moment of ``u``, and the
    conormal and normal of the placement ``X + at`` and of the reference."""
    ref = reference_frame(disc)
    A = kinematics.first_fundamental_form(ref.tangents)
    A_inverse = ufl.inv(A)
    _, kappa = strains(disc, u, nonlinear)
    moment = resultant(kappa, A_inverse, material.poisson, material.bending_rigidity)
    conormal_ref = disc.outward_conormal(disc.X)
    covariant = ufl.as_vector([ufl.dot(conormal_ref, t) for t in ref.tangents])
    normal_moment = ufl.dot(covariant, moment * covariant)
    x = disc.position(at)
    return {
        "moment": normal_moment,
        "conormal": disc.outward_conormal(x),
        "normal": disc.frame(x).normal,
        "conormal_ref": conormal_ref,
        "normal_ref": ref.normal,
    }


def _edge_energy(moment, kink, material: Material, edges: EdgeSet, penalty) -> ufl.Form:
    stiffness = penalty * material.bending_rigidity / edges.size
    return (moment * kink + 0.5 * stiffness * kink**2) * edges.density * edges.measure


def kink_energy(
    disc: ShellDiscretisation, u, material: Material, penalty, nonlinear: bool = True,
    interior: bool = True, clamped: Sequence[EdgeSet] = (),
    symmetry: Sequence[tuple[EdgeSet, object]] = (),
) -> ufl.Form:
    """Every edge term of the model in one form: the symmetric interior penalty on the
    interior edges (``interior``), the Nitsche terms of the ``clamped`` edges and of the
    ``symmetry`` edges (pairs of edges and the unit normal of their plane).

    The cell quantities are built once for all terms and, for Koiter's linear model
    (``nonlinear`` False), the kinks are linearised together: the form is the sum of
    :func:`interior_kink_energy`, :func:`clamped_kink_energy` and
    :func:`symmetry_kink_energy`, with the shared parts built once.

    Interior edges: ``{M} (c - c_0) + alpha D / (2 h) (c - c_0)^2`` with ``c_0`` the
    reference kink. Clamped edges: the kink against the reference normal, which is zero in
    the reference state. Symmetry edges: the model is half of a symmetric structure, so its
    share of the whole structure's edge term on the plane, ``1/2 ({M} c + alpha D / (2 h)
    c^2)`` with the mirror kink ``c``, is ``M theta + alpha D / h theta^2`` with
    ``theta = c / 2``: the clamped edge's term with ``theta`` for its kink (twice its
    penalty). With ``c`` in place of ``theta`` the consistency term would count the moment
    twice and the symmetry hold only through the penalty, to first order in h.
    """
    # Koiter's model (not nonlinear) takes the first-order change of each kink in ``u``: the
    # kinks are written at the placement X + origin, origin a displacement that stays zero,
    # and differentiated towards u (linearise)
    origin = u if nonlinear else fem.Function(u.function_space, name="kink_origin")
    q = _side_quantities(disc, u, origin, material, nonlinear)
    # per term: moment, kink, reference kink (None: zero), kink scale, edges, penalty factor
    terms = []
    if interior:
        current = kinematics.kink_angle(q["conormal"]("+"), q["normal"]("+"), q["normal"]("-"))
        reference = kinematics.kink_angle(
            q["conormal_ref"]("+"), q["normal_ref"]("+"), q["normal_ref"]("-"))
        mean_moment = 0.5 * (q["moment"]("+") + q["moment"]("-"))
        terms.append((mean_moment, current, reference, 1.0, disc.interior_edges, 1.0))
    for edges in clamped:
        current = kinematics.kink_angle(q["conormal"], q["normal"], q["normal_ref"])
        terms.append((q["moment"], current, None, 1.0, edges, 1.0))
    for edges, plane_normal in symmetry:
        mirror = ufl.Identity(3) - 2 * ufl.outer(plane_normal, plane_normal)
        current = kinematics.kink_angle(q["conormal"], q["normal"], mirror * q["normal"])
        reference = kinematics.kink_angle(
            q["conormal_ref"], q["normal_ref"], mirror * q["normal_ref"])
        terms.append((q["moment"], current, reference, 0.5, edges, 2.0))
    if not terms:
        raise ValueError("kink_energy: no edges asked for")
    if nonlinear:
        kinks = [current if reference is None else current - reference
                 for _, current, reference, *_rest in terms]
    else:  # the change from the reference kink, linear in u
        kinks = linearise([term[1] for term in terms], origin, u)
    return sum_forms([
        _edge_energy(moment, scale * kink, material, edges, factor * penalty)
        for kink, (moment, _, _, scale, edges, factor) in zip(kinks, terms, strict=True)
    ])


def interior_kink_energy(
    disc: ShellDiscretisation, u, material: Material, penalty, nonlinear: bool = True
) -> ufl.Form:
    """Symmetric interior penalty on every interior edge, relative to the reference kink."""
    return kink_energy(disc, u, material, penalty, nonlinear)


def clamped_kink_energy(
    disc: ShellDiscretisation, u, material: Material, edges: EdgeSet, penalty,
    nonlinear: bool = True,
) -> ufl.Form:
    """Nitsche condition for a clamped edge: the conormal stays the reference one."""
    return kink_energy(disc, u, material, penalty, nonlinear, interior=False, clamped=[edges])


def symmetry_kink_energy(
    disc: ShellDiscretisation, u, material: Material, edges: EdgeSet, plane_normal, penalty,
    nonlinear: bool = True,
) -> ufl.Form:
    """Nitsche condition for a symmetry edge: the shell's rotation out of its symmetric
    position, half its kink against its mirror image (:func:`kink_energy`)."""
    return kink_energy(disc, u, material, penalty, nonlinear, interior=False,
                       symmetry=[(edges, plane_normal)])


def linearise(expressions: Sequence, origin: fem.Function, u) -> list:
    """First-order parts in ``u`` of scalar ``expressions`` of the displacement ``origin``,
    at ``origin = 0`` (Gateaux derivatives towards ``u``, ``origin`` kept zero; one each: an
    interior-edge kink and a boundary one cannot share a derivative).

    The derivatives stay unexpanded: the form compiler expands them with the rest of the
    form when it compiles it, and a form found in the JIT cache never pays for it (expanded
    here, at every build, it was the largest part of building a linear model). ``origin`` is
    a coefficient of the form, always zero, so the kernels differentiate at the reference
    placement.
    """
    return [ufl.derivative(expression, origin, u) for expression in expressions]
