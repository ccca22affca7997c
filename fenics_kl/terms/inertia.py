"""Kinetic energy: consistent mass (seed eq. (35)) and rotary inertia as an effect."""

from __future__ import annotations

import ufl

from fenics_kl import kinematics
from fenics_kl.constitutive import Material
from fenics_kl.discretisation import ShellDiscretisation


def mass_form(
    disc: ShellDiscretisation, trial, test, material: Material, rotary_inertia: bool = False
) -> ufl.Form:
    """``int rho h v . w dA`` (+ ``rho h^3/12 dn(v) . dn(w)`` with rotary inertia)."""
    density = material.density * material.thickness
    form = density * ufl.dot(disc.embed(trial), disc.embed(test)) * disc.area_density * disc.dx
    if rotary_inertia:
        ref = disc.frame(disc.X)
        form += (
            material.density * material.thickness**3 / 12
            * ufl.dot(_normal_variation(disc, ref, trial), _normal_variation(disc, ref, test))
            * disc.area_density * disc.dx
        )
    return form


def _normal_variation(disc: ShellDiscretisation, ref, w):
    """Linearised normal ``dn = -A^{ab} (N . w_{,b}) A_a`` at the reference."""
    A_inverse = ufl.inv(kinematics.first_fundamental_form(ref.tangents))
    # tangents are linear in the placement: those of w itself are w_{,alpha} (``X + w`` with
    # w an Argument would be a sum of mixed arity, which UFL refuses in a bilinear form)
    dw = list(disc.frame(w).tangents)
    n = len(ref.tangents)
    return -sum(
        A_inverse[a, b] * ufl.dot(ref.normal, dw[b]) * ref.tangents[a]
        for a in range(n) for b in range(n)
    )
