"""Reference meridians ``xi -> (R(xi), Z(xi))``, xi in [0, 1], of the built-in shells of
revolution; xi is proportional to the reference arclength.

``xi = 0`` is the pole (R = 0) of disks and caps, the bottom of a cylinder, the first point of
a point list.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fenics_kl.geometry.kinds import KINDS

Meridian = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def disk(radius: float) -> Meridian:
    return lambda xi: (radius * xi, 0.0 * xi)


def spherical_cap(R: float, a: float,
                  offset: Callable[[np.ndarray], np.ndarray] | None = None) -> Meridian:
    """Cap of a sphere of radius R over a base of radius a; base at z = 0, apex up.

    ``offset(r)``: an imperfect cap, the sphere moved by ``-offset`` along its outward
    normal at the point of radius ``r`` (positive: towards the centre; xi then stays nearly,
    not exactly, proportional to arclength). The base circle is unchanged if offset(a) = 0.
    """
    alpha = np.arcsin(a / R)

    def meridian(xi):
        phi = alpha * np.asarray(xi, dtype=float)
        rho = R if offset is None else R - offset(R * np.sin(phi))
        return rho * np.sin(phi), rho * np.cos(phi) - R * np.cos(alpha)

    return meridian


def dimple(depth: float, radius: float) -> Callable[[np.ndarray], np.ndarray]:
    """Axisymmetric dimple ``depth (1 - (r/b)^2)^2`` for ``r < b = radius``, 0 beyond: smooth
    at the apex, value and slope zero at ``r = b``."""
    return lambda r: depth * np.clip(1.0 - (np.asarray(r) / radius) ** 2, 0.0, None) ** 2


def cylinder(R: float, L: float) -> Meridian:
    return lambda xi: (R + 0.0 * xi, L * xi)


def polyline(points: list[list[float]]) -> Meridian:
    """Meridian through the given [r, z] points: a monotone cubic (Fritsch–Carlson) in
    arclength, so a smooth curve is reproduced to fourth order and no overshoot is added."""
    p = np.asarray(points, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    s /= s[-1]

    def hermite(values: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        h = np.diff(s)
        delta = np.diff(values) / h
        slope = np.zeros_like(values)
        slope[1:-1] = np.where(delta[:-1] * delta[1:] > 0,
                               2 / (1 / np.where(delta[:-1] == 0, 1, delta[:-1])
                                    + 1 / np.where(delta[1:] == 0, 1, delta[1:])), 0.0)
        slope[0], slope[-1] = delta[0], delta[-1]

        def evaluate(xi: np.ndarray) -> np.ndarray:
            i = np.clip(np.searchsorted(s, xi, side="right") - 1, 0, len(h) - 1)
            t = (xi - s[i]) / h[i]
            h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
            h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
            return (h00 * values[i] + h10 * h[i] * slope[i] + h01 * values[i + 1]
                    + h11 * h[i] * slope[i + 1])

        return evaluate

    r, z = hermite(p[:, 0]), hermite(p[:, 1])
    return lambda xi: (r(np.asarray(xi, dtype=float)), z(np.asarray(xi, dtype=float)))


def curve_points(path: str) -> list[list[float]]:
    """Nodes of the 1D gmsh mesh of a curve drawn in the x-y plane, in order along it, as
    ``[r, z] = [x, y]``, starting at the end nearer the axis."""
    import gmsh

    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.open(path)
        if not gmsh.model.mesh.getNodes(1)[0].size:
            gmsh.model.mesh.generate(1)
        tags, coordinates, _ = gmsh.model.mesh.getNodes()
        position = dict(zip(tags.tolist(), coordinates.reshape(-1, 3)[:, :2].tolist(),
                            strict=True))
        links: dict[int, list[int]] = {}
        for element_type, _, nodes in zip(*gmsh.model.mesh.getElements(1), strict=True):
            corners = nodes.reshape(-1, gmsh.model.mesh.getElementProperties(element_type)[3])
            for a, b in corners[:, :2].tolist():
                links.setdefault(a, []).append(b)
                links.setdefault(b, []).append(a)
    finally:
        gmsh.clear()
        if not initialised:
            gmsh.finalize()
    ends = [n for n, neighbours in links.items() if len(neighbours) == 1]
    if len(ends) != 2 or any(len(v) > 2 for v in links.values()):
        raise ValueError(f"{path}: expected one open curve (a meridian), not a branched or "
                         "closed set of curves")
    start = min(ends, key=lambda n: abs(position[n][0]))
    order, previous = [start], None
    while len(order) < len(links):
        following = [n for n in links[order[-1]] if n != previous]
        previous = order[-1]
        order.append(following[0])
    return [position[n] for n in order]


def disk_of(geometry: dict) -> Meridian:
    return disk(geometry["radius"])


def spherical_cap_of(geometry: dict) -> Meridian:
    """The cap, with the dimple of ``[geometry] imperfection`` when given."""
    imperfection = geometry.get("imperfection")
    offset = None if imperfection is None else dimple(
        imperfection["depth"], imperfection["width"] * geometry["a"])
    return spherical_cap(geometry["R"], geometry["a"], offset)


def cylinder_of(geometry: dict) -> Meridian:
    return cylinder(geometry["R"], geometry["L"])


def polyline_of(geometry: dict) -> Meridian:
    """Through ``points``, or along the curve of the ``gmsh`` file."""
    return polyline(geometry["points"] or curve_points(geometry["gmsh"]))


def from_scene(geometry: dict) -> Meridian:
    """The meridian of a validated ``[geometry]`` table, by its kind's generator
    (:mod:`fenics_kl.geometry.kinds`)."""
    spec = KINDS.get(("axisymmetric", geometry["kind"]))
    if spec is None:
        raise ValueError(f"not a meridian geometry: {geometry['kind']}")
    return globals()[spec.generator](geometry)


#: which end of the meridian mesh each named boundary is (see models.axisymmetric tags)
BOUNDARY_ENDS = {"edge": "outer", "top": "outer", "end": "outer", "bottom": "inner",
                 "start": "inner"}
