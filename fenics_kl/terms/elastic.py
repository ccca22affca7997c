"""Membrane and bending energy of the shell (seed eq. (51)), thin-limit or exact-shifter law."""

from __future__ import annotations

import ufl

from fenics_kl import kinematics
from fenics_kl.constitutive import (
    Material,
    shifter_coupling_energy_density,
    strain_energy_density,
)
from fenics_kl.discretisation import ShellDiscretisation, SurfaceFrame


def reference_frame(disc: ShellDiscretisation) -> SurfaceFrame:
    return disc.frame(disc.X)


def strains(
    disc: ShellDiscretisation,
    u: ufl.core.expr.Expr,
    nonlinear: bool = True,
) -> tuple[ufl.core.expr.Expr, ufl.core.expr.Expr]:
    """Membrane and bending strains of the displacement ``u`` (eq. (19) or Koiter's, sec. 8 (i))."""
    ref = reference_frame(disc)
    A = kinematics.first_fundamental_form(ref.tangents)
    if nonlinear:
        cur = disc.frame(disc.position(u))
        a = kinematics.first_fundamental_form(cur.tangents)
        b = kinematics.second_fundamental_form(cur.second_derivatives, cur.normal)
        B = kinematics.second_fundamental_form(ref.second_derivatives, ref.normal)
        return kinematics.membrane_strain(a, A), kinematics.bending_strain(b, B)
    # Koiter's measures: derivatives of u from the difference of the two frames, which is
    # linear in u (tangents and second derivatives are linear in the placement).
    cur = disc.frame(disc.position(u))
    w = [ta - tA for ta, tA in zip(cur.tangents, ref.tangents, strict=True)]
    ww = [
        [xa - XA for xa, XA in zip(row, ref_row, strict=True)]
        for row, ref_row in zip(cur.second_derivatives, ref.second_derivatives, strict=True)
    ]
    A_inverse = ufl.inv(A)
    membrane = kinematics.linearised_membrane_strain(ref.tangents, w)
    bending = kinematics.linearised_bending_strain(
        ref.tangents, ref.second_derivatives, ref.normal, A_inverse, w, ww
    )
    return membrane, bending


def strain_energy(
    disc: ShellDiscretisation,
    u: ufl.core.expr.Expr,
    material: Material,
    membrane: bool = True,
    bending: bool = True,
    nonlinear: bool = True,
    curvature_coupling: bool = False,
) -> ufl.Form:
    """``int W(eps, kappa) dA`` with only the asked-for parts (eq. (51))."""
    ref = reference_frame(disc)
    A = kinematics.first_fundamental_form(ref.tangents)
    A_inverse = ufl.inv(A)
    eps, kappa = strains(disc, u, nonlinear)
    density = strain_energy_density(
        eps if membrane else None, kappa if bending else None, A_inverse, material
    )
    if curvature_coupling:
        B = kinematics.second_fundamental_form(ref.second_derivatives, ref.normal)
        density += shifter_coupling_energy_density(eps, kappa, A_inverse, B, material)
    return density * disc.area_density * disc.dx
