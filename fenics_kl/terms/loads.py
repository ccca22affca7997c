"""Load potentials, each linear in the load factor (seed eq. (52), (62)).

The total potential is ``Pi = U(u) + load * sum_i (magnitude_i / primary) P_i(u)``; each
``P_i`` below is the potential of a unit load of its kind.
"""

from __future__ import annotations

import ufl

from fenics_kl.discretisation import ShellDiscretisation


def follower_pressure_potential(disc: ShellDiscretisation, u) -> ufl.Form:
    """Live pressure through the enclosed volume, ``P = V(x)`` (eq. (62)).

    Positive pressure pushes against the reference normal; the potential is exact, so the
    tangent stays symmetric.
    """
    return disc.enclosed_volume(disc.position(u)) * disc.dx


def dead_pressure_potential(disc: ShellDiscretisation, u) -> ufl.Form:
    """Pressure fixed in direction and size: ``P = int N . u dA``."""
    normal = disc.frame(disc.X).normal
    return ufl.dot(normal, disc.embed(u)) * disc.area_density * disc.dx


def distributed_force_potential(disc: ShellDiscretisation, u, direction) -> ufl.Form:
    """Dead force per unit reference area (self-weight): ``P = -int q . u dA``."""
    return -ufl.dot(direction, disc.embed(u)) * disc.area_density * disc.dx


def line_force_potential(disc: ShellDiscretisation, u, direction, measure, density) -> ufl.Form:
    """Dead force per unit reference edge length: ``P = -int f . u dl``."""
    return -ufl.dot(direction, disc.embed(u)) * density * measure


def edge_rotation(disc: ShellDiscretisation, u) -> ufl.core.expr.Expr:
    """Exact rotation angle of the outward conormal about the edge tangent, from the reference.

    ``theta = atan2(nu . N, nu . nu_0)`` with ``nu`` the current outward unit conormal and
    ``nu_0``, ``N`` the reference conormal and normal: positive when the edge rolls towards the
    reference normal. The value lies in (-pi, pi] and jumps by 2 pi when the conormal passes
    ``-nu_0``; its derivatives ``(nu_0 . nu dnu . N - N . nu dnu . nu_0) / |...|^2`` do not,
    so the residual and tangent of a potential in ``theta`` follow a full roll-up.
    """
    conormal = disc.outward_conormal(disc.position(u))
    reference = disc.outward_conormal(disc.X)
    normal = disc.frame(disc.X).normal
    return ufl.atan2(ufl.dot(conormal, normal), ufl.dot(conormal, reference))


def edge_moment_potential(disc: ShellDiscretisation, u, edges) -> ufl.Form:
    """Dead couple per unit reference edge length about the edge tangent: ``P = -int theta dl``.

    ``theta`` is :func:`edge_rotation`; a positive moment rolls the shell towards its reference
    normal (a strip of bending stiffness ``EI`` and length ``L`` under ``M = 2 pi EI / L`` per
    unit width closes into a circle). ``edges`` is an :class:`~fenics_kl.discretisation.EdgeSet`.
    """
    return -edge_rotation(disc, u) * edges.density * edges.measure
