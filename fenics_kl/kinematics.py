"""Kirchhoff–Love kinematics: one implementation for the surface and the meridian model.

A model supplies, in its surface coordinates xi^alpha (alpha = 1, 2), the covariant tangents
``a_alpha = x_{,alpha}``, the second derivatives ``x_{,alpha beta}`` and the unit normal of a
placement ``x`` (all as 3-vectors, ``ufl`` expressions). Everything below is written once on
those objects (seed section 3):

* first fundamental form ``a_{alpha beta} = a_alpha . a_beta``;
* second fundamental form with the paper's single sign convention (Remark 2)
  ``b~_{alpha beta} = -x_{,alpha beta} . n``;
* Green–Lagrange membrane and bending strains (Definition 2, eq. (19))
  ``epsilon = (a - A) / 2`` and ``kappa = b~ - B~``, exactly objective (Theorem 2);
* Koiter's linear measures (section 8 (i)), the ``geometric_nonlinearity = false`` effect.
"""

from __future__ import annotations

from collections.abc import Sequence

import ufl


def unit_normal(a1: ufl.core.expr.Expr, a2: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """Normal slaved to the tangents by the Kirchhoff–Love constraint, eq. (15)."""
    c = ufl.cross(a1, a2)
    return c / ufl.sqrt(ufl.dot(c, c))


def first_fundamental_form(tangents: Sequence[ufl.core.expr.Expr]) -> ufl.core.expr.Expr:
    """Covariant metric ``a_{alpha beta} = a_alpha . a_beta`` of a placement."""
    return ufl.as_matrix([[ufl.dot(ta, tb) for tb in tangents] for ta in tangents])


def second_fundamental_form(
    second_derivatives: Sequence[Sequence[ufl.core.expr.Expr]], normal: ufl.core.expr.Expr
) -> ufl.core.expr.Expr:
    """``b~_{alpha beta} = -x_{,alpha beta} . n`` (Remark 2 sign convention)."""
    return ufl.as_matrix([[-ufl.dot(xab, normal) for xab in row] for row in second_derivatives])


def membrane_strain(a: ufl.core.expr.Expr, A: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """Green–Lagrange membrane strain ``(a - A) / 2``, eq. (19)."""
    return 0.5 * (a - A)


def bending_strain(b: ufl.core.expr.Expr, B: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """Green–Lagrange bending strain ``b~ - B~``, eq. (19)."""
    return b - B


def christoffel_symbols(
    tangents: Sequence[ufl.core.expr.Expr],
    second_derivatives: Sequence[Sequence[ufl.core.expr.Expr]],
    A_inverse: ufl.core.expr.Expr,
) -> list[list[list[ufl.core.expr.Expr]]]:
    """``Gamma^delta_{alpha beta} = A^{delta gamma} A_gamma . X_{,alpha beta}`` of the reference."""
    n = len(tangents)
    return [
        [
            [
                sum(A_inverse[d, g] * ufl.dot(tangents[g], second_derivatives[a][b])
                    for g in range(n))
                for b in range(n)
            ]
            for a in range(n)
        ]
        for d in range(n)
    ]


def linearised_membrane_strain(
    tangents: Sequence[ufl.core.expr.Expr], displacement_derivatives: Sequence[ufl.core.expr.Expr]
) -> ufl.core.expr.Expr:
    """Koiter's membrane measure ``(A_a . u_{,b} + A_b . u_{,a}) / 2`` (section 8 (i))."""
    t, w = tangents, displacement_derivatives
    n = len(t)
    return ufl.as_matrix(
        [[0.5 * (ufl.dot(t[a], w[b]) + ufl.dot(t[b], w[a])) for b in range(n)] for a in range(n)]
    )


def linearised_bending_strain(
    tangents: Sequence[ufl.core.expr.Expr],
    second_derivatives: Sequence[Sequence[ufl.core.expr.Expr]],
    normal: ufl.core.expr.Expr,
    A_inverse: ufl.core.expr.Expr,
    displacement_derivatives: Sequence[ufl.core.expr.Expr],
    displacement_second_derivatives: Sequence[Sequence[ufl.core.expr.Expr]],
) -> ufl.core.expr.Expr:
    """Koiter's bending measure, the linearisation of ``b~`` at the reference (section 8 (i)).

    ``kappa_lin_{alpha beta} = -(u_{,alpha beta} - Gamma^delta_{alpha beta} u_{,delta}) . N``.
    """
    gamma = christoffel_symbols(tangents, second_derivatives, A_inverse)
    w, ww = displacement_derivatives, displacement_second_derivatives
    n = len(tangents)
    return ufl.as_matrix(
        [
            [
                -ufl.dot(ww[a][b] - sum(gamma[d][a][b] * w[d] for d in range(n)), normal)
                for b in range(n)
            ]
            for a in range(n)
        ]
    )


def kink_angle(
    conormal: ufl.core.expr.Expr, normal: ufl.core.expr.Expr, normal_other: ufl.core.expr.Expr
) -> ufl.core.expr.Expr:
    """Kink of a C0 surface across an edge, with the sign of ``b~`` (Remark 2).

    With ``nu_+``, ``nu_-`` the outward unit conormals of the two cells meeting at the edge
    and ``n_+``, ``n_-`` their normals, the jump of ``x_{,nu}`` across the edge is
    ``-(nu_+ + nu_-)``, so the concentrated part of ``b~_{nu nu} = -x_{,nu nu} . n`` is
    ``(nu_+ + nu_-) . n`` with ``n`` the mean normal, i.e. ``(nu_+ . n_- + nu_- . n_+) / 2``
    (``nu . n = 0`` on each side). Both cells share the edge tangent ``e`` (the placement is
    continuous) and ``nu = e x n`` up to the edge's orientation, so the two products are equal:
    the kink is ``nu_+ . n_- = e . (n_+ x n_-)``, the sine of the kink angle, symmetric in the
    two sides and independent of the edge orientation. Evaluating one product instead of the
    symmetric mean halves what the form compiler generates for the interior-edge tangent (the
    identity is checked in ``tests/test_surface.py``). At a clamped or symmetry edge the other
    side is the prescribed (reference) normal or the mirror image.
    """
    return ufl.dot(conormal, normal_other)
