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

import ufl
from dolfinx import fem
from ufl.algorithms import expand_derivatives

from fenics_kl import kinematics
from fenics_kl.constitutive import Material, resultant
from fenics_kl.models.base import EdgeSet, ShellDiscretisation
from fenics_kl.terms.elastic import reference_frame, strains


def _side_quantities(disc: ShellDiscretisation, u, material: Material, nonlinear: bool):
    """Cell-level expressions, restricted later: normal moment, conormals and normals."""
    ref = reference_frame(disc)
    A = kinematics.first_fundamental_form(ref.tangents)
    A_inverse = ufl.inv(A)
    _, kappa = strains(disc, u, nonlinear)
    moment = resultant(kappa, A_inverse, material.poisson, material.bending_rigidity)
    conormal_ref = disc.outward_conormal(disc.X)
    covariant = ufl.as_vector([ufl.dot(conormal_ref, t) for t in ref.tangents])
    normal_moment = ufl.dot(covariant, moment * covariant)
    x = disc.position(u)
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


def interior_kink_energy(
    disc: ShellDiscretisation, u, material: Material, penalty, nonlinear: bool = True
) -> ufl.Form:
    """Symmetric interior penalty on every interior edge, relative to the reference kink."""
    q = _side_quantities(disc, u, material, nonlinear)
    current = kinematics.kink_angle(q["conormal"]("+"), q["normal"]("+"), q["normal"]("-"))
    reference = kinematics.kink_angle(
        q["conormal_ref"]("+"), q["normal_ref"]("+"), q["normal_ref"]("-")
    )
    if not nonlinear:
        current = reference + linearise(current, u)
    mean_moment = 0.5 * (q["moment"]("+") + q["moment"]("-"))
    return _edge_energy(mean_moment, current - reference, material, disc.interior_edges, penalty)


def clamped_kink_energy(
    disc: ShellDiscretisation, u, material: Material, edges: EdgeSet, penalty,
    nonlinear: bool = True,
) -> ufl.Form:
    """Nitsche condition for a clamped edge: the conormal stays the reference one."""
    q = _side_quantities(disc, u, material, nonlinear)
    kink = kinematics.kink_angle(q["conormal"], q["normal"], q["normal_ref"])
    if not nonlinear:
        kink = linearise(kink, u)  # zero in the reference state
    return _edge_energy(q["moment"], kink, material, edges, penalty)


def symmetry_kink_energy(
    disc: ShellDiscretisation, u, material: Material, edges: EdgeSet, plane_normal, penalty,
    nonlinear: bool = True,
) -> ufl.Form:
    """Nitsche condition for a symmetry edge: the shell's rotation out of its symmetric
    position, half its kink against its mirror image.

    The model is half of a symmetric structure, so its share of the whole structure's edge
    term on the plane, ``1/2 ({M} c + alpha D / (2 h) c^2)`` with the mirror kink ``c``, is
    ``M theta + alpha D / h theta^2`` with ``theta = c / 2``: the clamped edge's term with
    ``theta`` for its kink (twice its penalty). With ``c`` in place of ``theta`` the
    consistency term would count the moment twice and the symmetry hold only through the
    penalty, to first order in h.
    """
    q = _side_quantities(disc, u, material, nonlinear)
    mirror = ufl.Identity(3) - 2 * ufl.outer(plane_normal, plane_normal)
    current = kinematics.kink_angle(q["conormal"], q["normal"], mirror * q["normal"])
    reference = kinematics.kink_angle(q["conormal_ref"], q["normal_ref"], mirror * q["normal_ref"])
    if not nonlinear:
        current = reference + linearise(current, u)
    theta = 0.5 * (current - reference)
    return _edge_energy(q["moment"], theta, material, edges, 2 * penalty)


def linearise(expression, u: fem.Function):
    """First-order part of ``expression`` in the displacement ``u`` at ``u = 0`` (Gateaux)."""
    direction = fem.Function(u.function_space)
    derivative = expand_derivatives(ufl.derivative(expression, u, direction))
    return ufl.replace(derivative, {u: ufl.zero(*u.ufl_shape), direction: u})
