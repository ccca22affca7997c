"""Surface meshes of the built-in shells (gmsh), for the surface model.

Every generator meshes a *parameter domain* (a rectangle, disk, sector or annulus in the
plane) with gmsh, maps its vertices through the exact parametrisation ``phi(xi)`` of the
reference surface and builds an affine (P1) triangle mesh in 3D from them. The per-cell
vertex parameters are kept (a DG1 field), so the surface model can interpolate the exact
reference surface ``X = phi(xi_h)`` at the nodes of any Lagrange degree (NOTES: affine cells
plus an isoparametric reference field). Boundaries are named facet tags.

Orientation: triangles are made counter-clockwise in the parameter plane and every ``phi``
has ``phi_{,1} x phi_{,2}`` along the chosen outward normal, so all cells are consistently
oriented (dolfinx keeps the input vertex order of simplices); user meshes are reoriented by a
breadth-first walk over edges (:func:`orient_triangles`), and :func:`check_orientation` refuses
a mesh whose neighbours disagree (dolfinx issue 2612).

Distortion (robustness tests, ``[mesh] distortion``): the interior vertices of a generated mesh
can be moved at random in the parameter plane (:func:`distort`), so the perturbed mesh still
lies exactly on the reference surface.

Geometries (parameters in the units of the scene):

* ``rectangular_plate`` (Lx, Ly), centred at the origin, in z = 0;
* ``strip`` (L, b): [0, L] x [0, b], boundaries ``root`` (x = 0) and ``tip`` (x = L);
* ``circular_plate`` (radius);
* ``spherical_cap`` (R, a | lambda): apex at the origin, centre of the sphere at (0, 0, -R);
* ``hemisphere`` (R, hole angle in degrees, optional quarter model), pole on +z;
* ``cylinder`` (R, L, angle in degrees; 360 closes it): axis x, crown on +z;
* ``scordelis_lo``: the cylindrical vault (R = 25, L = 50, 40 degrees half angle by default);
* ``slit_annulus`` (inner and outer radius);
* ``gmsh`` (file): a user ``.geo`` / ``.msh`` whose physical curves name the boundaries
  (second-order triangles: the quadratic surface of their nodes; first-order: the P1 mesh
  itself, flat facets).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from dolfinx.graph import adjacencylist
from dolfinx.io import distribute_entity_data
from mpi4py import MPI

from fenics_kl import compat
from fenics_kl.geometry.kinds import SURFACES

SurfaceMap = Callable[[np.ndarray], np.ndarray]  # (2, N) parameters -> (3, N) points


@dataclass
class SurfaceMesh:
    """A P1 triangle mesh in 3D with named boundaries and its exact parametrisation."""

    mesh: dmesh.Mesh
    facet_tags: dmesh.MeshTags
    boundaries: dict[str, int]  # name -> facet tag
    parameters: fem.Function | None  # DG1 field of the vertex parameters (None: flat facets)
    surface_map: SurfaceMap | None  # phi: parameters -> reference points
    planes: dict[str, np.ndarray] = field(default_factory=dict)  # boundary -> plane normal
    kind: str = ""
    info: dict = field(default_factory=dict)
    #: boundary -> projection of parameters onto its exact (curved) parameter curve, applied
    #: to the nodes of the reference field on that boundary (the P1 chord is not the curve)
    snap: dict[str, Callable[[np.ndarray], np.ndarray]] = field(default_factory=dict)
    #: user mesh of second-order triangles: the DG2 field of its node positions (the curved
    #: reference surface gmsh meshed), else None
    nodes: fem.Function | None = None

    def facets(self, name: str) -> np.ndarray:
        """Local facet indices of a named boundary."""
        if name not in self.boundaries:
            raise KeyError(f"unknown boundary {name!r}; known: {', '.join(self.boundaries)}")
        return self.facet_tags.find(self.boundaries[name])


# -- orientation ----------------------------------------------------------------------------
def orient_triangles(cells: np.ndarray) -> np.ndarray:
    """Reorder vertices so that neighbours traverse their shared edge in opposite directions.

    Breadth-first over the edge graph, keeping the first cell of every connected component;
    raises ``ValueError`` for a non-orientable surface (a Moebius strip).
    """
    cells = np.array(cells, dtype=np.int64, copy=True)
    edge_cells: dict[tuple[int, int], list[int]] = {}
    for c, (a, b, d) in enumerate(cells):
        for p, q in ((a, b), (b, d), (d, a)):
            edge_cells.setdefault((min(p, q), max(p, q)), []).append(c)

    def direction(c: int, p: int, q: int) -> int:
        a, b, d = cells[c]
        return 1 if (p, q) in ((a, b), (b, d), (d, a)) else -1

    done = np.zeros(len(cells), dtype=bool)
    for seed in range(len(cells)):
        if done[seed]:
            continue
        done[seed] = True
        queue = deque([seed])
        while queue:
            c = queue.popleft()
            a, b, d = cells[c]
            for p, q in ((a, b), (b, d), (d, a)):
                for other in edge_cells[(min(p, q), max(p, q))]:
                    if other == c:
                        continue
                    consistent = direction(other, p, q) != direction(c, p, q)
                    if done[other]:
                        if not consistent:
                            raise ValueError("surface mesh is not orientable")
                        continue
                    if not consistent:
                        cells[other, [1, 2]] = cells[other, [2, 1]]
                    done[other] = True
                    queue.append(other)
    return cells


def check_orientation(msh: dmesh.Mesh) -> None:
    """Refuse a mesh with neighbouring cells of opposite orientation (dolfinx issue 2612)."""
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    msh.topology.create_connectivity(tdim - 1, 0)
    f2c = msh.topology.connectivity(tdim - 1, tdim)
    f2v = msh.topology.connectivity(tdim - 1, 0)
    c2v = msh.topology.connectivity(tdim, 0)
    offsets = f2c.offsets
    interior = np.flatnonzero(np.diff(offsets) == 2)  # with shared_facet ghosts: all of them
    pairs = f2c.array[offsets[interior][:, None] + np.arange(2)]
    ends = f2v.array.reshape(-1, 2)[interior]
    verts = c2v.array.reshape(-1, 3)

    def sense(cell):
        v = verts[cell]
        nxt = np.roll(v, -1, axis=1)
        forward = ((v == ends[:, :1]) & (nxt == ends[:, 1:])).any(axis=1)
        return np.where(forward, 1, -1)

    bad = sense(pairs[:, 0]) == sense(pairs[:, 1]) if interior.size else np.zeros(0, bool)
    if msh.comm.allreduce(int(bad.sum()), op=MPI.SUM):
        raise ValueError(
            "inconsistent cell orientation: neighbouring triangles have opposite normals "
            "(dolfinx issue 2612); reorient the input with orient_triangles"
        )


# -- conformity -----------------------------------------------------------------------------
def _where(points: np.ndarray, vertex: int) -> str:
    return "(" + ", ".join(f"{c:.6g}" for c in points[vertex]) + ")"


def check_conforming(points: np.ndarray, cells: np.ndarray) -> None:
    """Refuse what the interior-penalty discretisation cannot take: no triangles, degenerate
    (zero-area) triangles, an edge of more than two triangles (non-manifold), or a T-junction
    (a vertex hanging on the interior of another triangle's edge; its two sides are then not
    connected). Raises ``ValueError`` naming the first offending place."""
    if len(cells) == 0:
        raise ValueError("empty mesh: no triangles (mesh the surfaces in 2D; a .msh with "
                         "physical groups keeps only the elements of its physical surfaces)")
    p = points[cells]
    areas = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    scale = np.ptp(points[np.unique(cells)], axis=0).max()
    if np.any(areas <= 1e-12 * scale**2):
        c = int(np.argmin(areas))
        raise ValueError(f"degenerate triangle (zero area) at {_where(points, cells[c, 0])}")
    edges, counts = edge_counts(cells)
    if np.any(counts > 2):
        e = edges[np.argmax(counts)]
        raise ValueError(f"non-manifold mesh: {int(np.sum(counts > 2))} edge(s) shared by more "
                         f"than two triangles, e.g. {_where(points, e[0])}-{_where(points, e[1])}")
    hanging = _hanging_vertex(points, edges[counts == 1])
    if hanging is not None:
        raise ValueError(f"T-junction: vertex {_where(points, hanging)} hangs on another "
                         "triangle's edge (the mesh is not conforming there)")


def _hanging_vertex(points: np.ndarray, boundary: np.ndarray) -> int | None:
    """A vertex inside a boundary edge ``(a, b)`` (within 5% of its length: a curved interface
    meshed twice bows off the chord) on a chain of boundary edges from ``a`` to ``b`` along it.
    A T-junction closes such a zero-width gap at both ends; the lips of a slit are open at one
    end and pass."""
    neighbours: dict[int, list[int]] = {}
    for a, b in boundary:
        neighbours.setdefault(int(a), []).append(int(b))
        neighbours.setdefault(int(b), []).append(int(a))

    def inside(m: int, a: int, b: int) -> bool:
        d = points[b] - points[a]
        t = np.dot(points[m] - points[a], d) / np.dot(d, d)
        off = np.linalg.norm(points[m] - points[a] - t * d)
        return 1e-9 < t < 1 - 1e-9 and off <= 0.05 * np.sqrt(np.dot(d, d))

    for a, b in boundary:
        a, b = int(a), int(b)
        for first in neighbours[a]:
            previous, m, chain = a, first, []
            while m != b and inside(m, a, b) and len(chain) < len(boundary):
                chain.append(m)
                following = [v for v in neighbours[m] if v != previous]
                if not following:
                    break
                previous, m = m, following[0]
            if m == b and chain:
                return chain[0]
    return None


# -- distorted meshes ----------------------------------------------------------------------
@dataclass(frozen=True)
class Distortion:
    """Random perturbation of the interior vertices of a generated mesh (``[mesh] distortion``,
    ``seed``): each moves by ``fraction`` of its shortest incident edge in a random direction
    of the parameter plane, so the exact map ``phi`` keeps every node on the reference surface
    (and the higher-order nodes, interpolated from the per-cell parameters, move with them)."""

    fraction: float
    seed: int = 0


def _signed_areas(params: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Twice the signed area of every triangle in the parameter plane."""
    p = params[cells]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def edge_counts(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All edges ``(E, 2)`` (sorted vertex pairs) of a triangle mesh and their numbers of cells
    (1: a boundary edge)."""
    edges = np.sort(cells[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(edges, axis=0, return_counts=True)


def distort(params: np.ndarray, cells: np.ndarray, distortion: Distortion) -> np.ndarray:
    """Parameters of the vertices after the perturbation (boundary vertices stay)."""
    edges, counts = edge_counts(cells)
    fixed = np.zeros(len(params), dtype=bool)
    fixed[edges[counts == 1].ravel()] = True
    fixed[np.setdiff1d(np.arange(len(params)), cells)] = True  # unused nodes
    lengths = np.linalg.norm(params[edges[:, 0]] - params[edges[:, 1]], axis=1)
    shortest = np.full(len(params), np.inf)
    np.minimum.at(shortest, edges[:, 0], lengths)
    np.minimum.at(shortest, edges[:, 1], lengths)
    angle = np.random.default_rng(distortion.seed).uniform(0, 2 * np.pi, len(params))
    step = distortion.fraction * np.where(fixed, 0.0, shortest)
    moved = params + step[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    if np.any(np.sign(_signed_areas(moved, cells)) != np.sign(_signed_areas(params, cells))):
        raise ValueError(f"mesh.distortion: {distortion.fraction:g} inverts triangles; "
                         "use a smaller distortion")
    return moved


# -- from gmsh to dolfinx -------------------------------------------------------------------
def _gmsh_triangles(gmsh) -> tuple[np.ndarray, np.ndarray, dict, dict, np.ndarray | None]:
    """Nodes, triangles, the line elements of named physical curves of the current model and,
    for second-order triangles, their mid-edge nodes (edges 01, 12, 20: gmsh's order)."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    points = coords.reshape(-1, 3)
    index = np.full(int(tags.max(initial=0)) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    types, _, nodes = gmsh.model.mesh.getElements(2)
    triangles, orders = [], set()
    for t, n in zip(types, nodes, strict=True):
        name, _, _, num_nodes, *_ = gmsh.model.mesh.getElementProperties(t)
        if not name.startswith("Triangle") or num_nodes not in (3, 6):
            raise ValueError(f"surface mesh element {name!r}: only first- and second-order "
                             "triangles are supported")
        triangles.append(index[n.astype(np.int64)].reshape(-1, num_nodes))
        orders.add(num_nodes)
    if len(orders) > 1:
        raise ValueError("surface mesh mixes first- and second-order triangles")
    elements = np.concatenate(triangles) if triangles else np.zeros((0, 3), np.int64)
    cells, mid_edges = elements[:, :3], (elements[:, 3:] if orders == {6} else None)
    lines, names = {}, {}
    for dim, tag in gmsh.model.getPhysicalGroups(1):
        name = gmsh.model.getPhysicalName(dim, tag) or f"boundary_{tag}"
        segments = []
        for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
            etypes, _, enodes = gmsh.model.mesh.getElements(1, entity)
            for t, n in zip(etypes, enodes, strict=True):
                num_nodes = gmsh.model.mesh.getElementProperties(t)[3]
                segments.append(index[n.astype(np.int64)].reshape(-1, num_nodes)[:, :2])
        lines[tag] = np.concatenate(segments) if segments else np.zeros((0, 2), np.int64)
        names[name] = tag
    return points, cells, lines, names, mid_edges


def second_order_nodes(points: np.ndarray, elements: np.ndarray, mid_edges: np.ndarray,
                       cells: np.ndarray) -> np.ndarray:
    """Per cell of ``cells`` (the triangles of ``elements``, possibly reoriented) the six node
    positions of its quadratic geometry in basix's P2 order: vertices, then the mid-edge nodes
    of the edges opposite vertex 0, 1, 2."""
    middle = {}
    for (a, b, c), (ab, bc, ca) in zip(elements, mid_edges, strict=True):
        for edge, node in (((a, b), ab), ((b, c), bc), ((c, a), ca)):
            middle[(min(edge), max(edge))] = node

    def mid(p, q):
        return middle[(min(p, q), max(p, q))]

    nodes = np.array([[a, b, c, mid(b, c), mid(a, c), mid(a, b)] for a, b, c in cells])
    return points[nodes]


def _build(
    comm: MPI.Comm,
    points: np.ndarray,
    cells: np.ndarray,
    lines: dict[int, np.ndarray],
    names: dict[str, int],
    surface_map: SurfaceMap | None,
    merge: bool,
    cell_nodes: np.ndarray | None = None,
) -> tuple[dmesh.Mesh, dmesh.MeshTags, fem.Function | None]:
    """Distribute the mesh (ghosts on shared facets, for dS under MPI) with tags and the
    per-cell reference data: the DG1 parameters of a parametrised kind, or the DG2 position of
    second-order ``cell_nodes`` (user meshes; None for first-order ones)."""
    if comm.rank == 0:
        params = points[:, :2]
        if surface_map is not None:
            x = surface_map(params.T).T
            # parameter domain: counter-clockwise triangles (phi keeps the outward normal)
            det = _signed_areas(params, cells)
            cells = cells.copy()
            cells[det < 0, 1:] = cells[det < 0, 2:0:-1]
        else:
            x = points  # user mesh: checked and oriented in _generate
        cell_params = params[cells]  # before merging: a seam keeps both parameter values
        if merge:  # identify the seam of a closed (periodic) parametrisation
            scale = np.abs(x).max() + 1.0
            _, first, inverse = np.unique(
                np.round(x / scale, 10), axis=0, return_index=True, return_inverse=True
            )
            renumber = first[inverse.ravel()]
            cells, lines = renumber[cells], {t: renumber[s] for t, s in lines.items()}
        # drop nodes no triangle uses (the centre point of a disk's arcs, merged seam nodes)
        used = np.unique(cells)
        renumber = np.full(len(x), -1, dtype=np.int64)
        renumber[used] = np.arange(len(used))
        x, cells = x[used], renumber[cells]
        lines = {t: renumber[s] for t, s in lines.items()}
        tag_list = sorted(lines)
        facets = np.concatenate([lines[t] for t in tag_list]) if tag_list else np.zeros((0, 2))
        values = np.concatenate(
            [np.full(len(lines[t]), t, dtype=np.int32) for t in tag_list]
        ) if tag_list else np.zeros(0, np.int32)
    else:
        x, cells = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        cell_params = np.zeros((0, 3, 2))
        facets, values = np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int32)
    names = comm.bcast(names, root=0)
    has_params = surface_map is not None
    element = basix.ufl.element("Lagrange", "triangle", 1, shape=(3,))
    partitioner = compat.shared_facet_partitioner()
    msh = compat.create_mesh(
        comm, np.asarray(cells, dtype=np.int64), np.asarray(x, dtype=np.float64),
        ufl.Mesh(element), partitioner=partitioner,
    )
    entities, tag_values = distribute_entity_data(
        msh, 1, np.asarray(facets, dtype=np.int64), np.asarray(values, dtype=np.int32)
    )
    msh.topology.create_connectivity(1, 2)
    tags = dmesh.meshtags_from_entities(
        msh, 1, adjacencylist(entities), np.asarray(tag_values, dtype=np.int32)
    )
    check_orientation(msh)
    parameter_field = None
    if has_params:
        all_params = comm.bcast(cell_params, root=0) if comm.size > 1 else cell_params
        W = fem.functionspace(msh, ("DG", 1, (3,)))
        parameter_field = fem.Function(W, name="parameters")
        original = msh.topology.original_cell_index
        dofs = W.dofmap.list  # per cell, local dofs in vertex order
        values3 = np.zeros((len(original), 3, 3))
        values3[:, :, :2] = all_params[original]
        array = parameter_field.x.array.reshape(-1, 3)
        array[dofs] = values3
    if comm.bcast(cell_nodes is not None, root=0):
        nodes = comm.bcast(cell_nodes, root=0) if comm.size > 1 else cell_nodes
        W = fem.functionspace(msh, ("DG", 2, (3,)))  # one dof per edge: no permutations
        parameter_field = fem.Function(W, name="second-order nodes")
        parameter_field.x.array.reshape(-1, 3)[W.dofmap.list] = nodes[
            msh.topology.original_cell_index]
    return msh, tags, parameter_field


def _generate(
    build_domain: Callable, surface_map: SurfaceMap | None, comm: MPI.Comm, merge: bool = False,
    distortion: Distortion | None = None,
) -> tuple[dmesh.Mesh, dmesh.MeshTags, dict, fem.Function | None]:
    """Run gmsh on rank 0 (``build_domain(gmsh)`` adds geometry, groups and meshes in 2D).

    Returns the mesh, its facet tags, the boundary names and the per-cell reference data of
    :func:`_build`.
    """
    import gmsh

    started = not gmsh.isInitialized()
    points = cells = lines = names = error = cell_nodes = None
    if comm.rank == 0:
        if started:
            gmsh.initialize(interruptible=False)
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("fenics_kl")
        try:
            build_domain(gmsh)
            points, elements, lines, names, mid_edges = _gmsh_triangles(gmsh)
            cells = elements
            if surface_map is None:
                check_conforming(points, cells)
                cells = orient_triangles(cells)
                if mid_edges is not None:
                    cell_nodes = second_order_nodes(points, elements, mid_edges, cells)
            elif distortion is not None and distortion.fraction > 0:
                points[:, :2] = distort(points[:, :2], cells, distortion)
        except Exception as exc:  # raised on every rank below, not only where gmsh ran
            error = str(exc).strip() or type(exc).__name__
        finally:
            gmsh.model.remove()
            if started:
                gmsh.finalize()
    error = comm.bcast(error, root=0)
    if error is not None:
        raise ValueError(error)
    msh, tags, params = _build(comm, points, cells, lines, names or {}, surface_map, merge,
                               cell_nodes)
    names = comm.bcast(names, root=0)
    return msh, tags, names, params


# -- parameter domains --------------------------------------------------------------------
def _rectangle(x0, x1, y0, y1, size, names, counts=None):
    """Rectangle [x0, x1] x [y0, y1]; ``names`` for the sides (bottom, right, top, left).

    ``counts = (nx, ny)`` makes a structured mesh with alternating diagonals.
    """

    def build(gmsh):
        geo = gmsh.model.geo
        corners = [geo.addPoint(x, y, 0, size) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        sides = [geo.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
        surface = geo.addPlaneSurface([geo.addCurveLoop(sides)])
        geo.synchronize()
        if counts is not None:
            for i, side in enumerate(sides):
                gmsh.model.mesh.setTransfiniteCurve(side, counts[i % 2] + 1)
            gmsh.model.mesh.setTransfiniteSurface(surface, "Alternate")
        _groups(gmsh, sides, names, surface)
        gmsh.model.mesh.generate(2)

    return build


def _groups(gmsh, curves, names, surface):
    grouped: dict[str, list[int]] = {}
    for curve, name in zip(curves, names, strict=True):
        if name is not None:
            grouped.setdefault(name, []).append(curve)
    for tag, (name, members) in enumerate(grouped.items(), start=1):
        gmsh.model.addPhysicalGroup(1, members, tag, name=name)
    gmsh.model.addPhysicalGroup(2, [surface], 1, name="surface")


def _disk(radius, size, inner=0.0, sector=None, names=("edge", "hole", "side0", "side1"),
          start=0.0):
    """Disk, annulus (``inner > 0``) or sector ``[start, start + sector]`` (radians) of the
    parameter plane (a sector of pi or more is meshed as arcs of at most pi/2: gmsh's circle
    arcs stay below pi).

    Curve names: outer arc, inner arc, side on theta = start, side on theta = start + sector.
    """

    def build(gmsh):
        geo = gmsh.model.geo
        centre = geo.addPoint(0, 0, 0, size)
        if sector is None:
            def circle(r):
                pts = [geo.addPoint(r * np.cos(t), r * np.sin(t), 0, size)
                       for t in np.linspace(0, 2 * np.pi, 4, endpoint=False)]
                return [geo.addCircleArc(pts[i], centre, pts[(i + 1) % 4]) for i in range(4)]

            outer = circle(radius)
            loops = [geo.addCurveLoop(outer)]
            curves, labels = list(outer), [names[0]] * 4
            if inner > 0:
                hole = circle(inner)
                loops.append(geo.addCurveLoop(hole))
                curves += hole
                labels += [names[1]] * 4
        else:
            pieces = int(np.ceil(sector / (np.pi / 2) - 1e-9))
            angles = start + np.linspace(0, sector, pieces + 1)

            def arcs(r, reverse=False):
                pts = [geo.addPoint(r * np.cos(t), r * np.sin(t), 0, size) for t in angles]
                if reverse:
                    pts = pts[::-1]
                return pts, [geo.addCircleArc(pts[i], centre, pts[i + 1]) for i in range(pieces)]

            outer_pts, arc = arcs(radius)
            if inner > 0:
                inner_pts, hole = arcs(inner, reverse=True)
                side0 = geo.addLine(inner_pts[-1], outer_pts[0])
                side1 = geo.addLine(outer_pts[-1], inner_pts[0])
                loop = [side0, *arc, side1, *hole]
                labels = [names[2], *[names[0]] * pieces, names[3], *[names[1]] * pieces]
            else:
                side0, side1 = geo.addLine(centre, outer_pts[0]), geo.addLine(outer_pts[-1], centre)
                loop = [side0, *arc, side1]
                labels = [names[2], *[names[0]] * pieces, names[3]]
            loops, curves = [geo.addCurveLoop(loop)], loop
        surface = geo.addPlaneSurface(loops)
        geo.synchronize()
        if sector is None and inner == 0:  # a node at the pole (the apex of a cap: probes)
            gmsh.model.mesh.embed(0, [centre], 2, surface)
        _groups(gmsh, curves, labels, surface)
        gmsh.model.mesh.generate(2)

    return build


def radial_snap(radius: float) -> Callable[[np.ndarray], np.ndarray]:
    """Project parameter points radially onto the circle of ``radius``."""
    return lambda xi: xi * (radius / np.hypot(xi[0], xi[1]))


# -- exact parametrisations ---------------------------------------------------------------
def plane_map(xi: np.ndarray) -> np.ndarray:
    return np.vstack([xi[0], xi[1], np.zeros_like(xi[0])])


def sphere_map(R: float) -> SurfaceMap:
    """Geodesic polar map of the parameter plane onto a sphere: apex at the origin, centre
    (0, 0, -R), ``|xi|`` the arclength from the apex (outward normal)."""

    def phi(xi):
        s = np.hypot(xi[0], xi[1])
        ratio = np.sinc(s / (np.pi * R))  # R sin(s/R) / s
        return np.vstack([ratio * xi[0], ratio * xi[1], R * np.cos(s / R) - R])

    return phi


def cylinder_map(R: float) -> SurfaceMap:
    """``(x, t) -> (x, R sin(t/R), R cos(t/R))``: axis x, t the arclength from the crown."""
    return lambda xi: np.vstack([xi[0], R * np.sin(xi[1] / R), R * np.cos(xi[1] / R)])


def polar_map(xi: np.ndarray) -> np.ndarray:
    """``(r, theta) -> (r cos theta, r sin theta, 0)`` (slit annulus)."""
    return np.vstack([xi[0] * np.cos(xi[1]), xi[0] * np.sin(xi[1]), np.zeros_like(xi[0])])


# -- generators ---------------------------------------------------------------------------
def _size(size: float | None, elements: int | None, length: float) -> tuple[float, int | None]:
    if elements is not None:
        return length / elements, int(elements)
    if size is None:
        raise ValueError("mesh: give 'size' (target edge length) or 'elements'")
    return float(size), None


E_X, E_Y, E_Z = np.eye(3)
AXES = {"x": E_X, "y": E_Y, "z": E_Z}


def symmetry_planes(symmetry, quarter: bool = False) -> tuple[str, ...]:
    """The coordinate planes (``"x"``: the plane x = 0, ...) a symmetric model is cut by;
    ``quarter`` is the older spelling of ``("x", "y")``."""
    planes = set(symmetry or ())
    if quarter:
        planes |= {"x", "y"}
    unknown = sorted(planes - set(AXES))
    if unknown:
        raise ValueError(f"symmetry: {unknown[0]!r} is not a coordinate plane; expected x, y, z")
    return tuple(sorted(planes))


def _sector(planes: tuple[str, ...], allowed: str = "xy"):
    """Sector of a disk-like parameter domain cut by the planes x = 0 and/or y = 0:
    ``(start, angle, name of the side at start, name of the side at start + angle)`` or
    None for the whole disk (polar angle = azimuth for every disk-like kind)."""
    extra = sorted(set(planes) - set(allowed))
    if extra:
        raise ValueError(f"symmetry: {extra[0]!r} is not a symmetry plane of this geometry; "
                         f"allowed: {', '.join(allowed)}")
    if set(planes) == {"x", "y"}:
        return 0.0, np.pi / 2, "symmetry_y", "symmetry_x"
    if planes == ("y",):
        return 0.0, np.pi, "symmetry_y", "symmetry_y"
    if planes == ("x",):
        return -np.pi / 2, np.pi, "symmetry_x", "symmetry_x"
    return None


def _disk_model(radius, h, planes, outer_name, inner=0.0):
    """``_disk`` for a whole, half or quarter model; returns (build, plane normals)."""
    cut = _sector(planes)
    if cut is None:
        return _disk(radius, h, inner=inner, names=(outer_name, "hole", None, None)), {}
    start, angle, side0, side1 = cut
    build = _disk(radius, h, inner=inner, sector=angle, start=start,
                  names=(outer_name, "hole", side0, side1))
    return build, {f"symmetry_{a}": AXES[a] for a in planes}


def rectangular_plate(Lx: float, Ly: float, size=None, elements=None, comm=MPI.COMM_WORLD,
                      structured: bool = True, distortion: Distortion | None = None,
                      symmetry: tuple[str, ...] = ()) -> SurfaceMesh:
    """Plate [-Lx/2, Lx/2] x [-Ly/2, Ly/2] in z = 0, normal +z; ``elements`` along Lx.

    ``symmetry`` ``("x",)``, ``("y",)`` or both keeps x >= 0 and/or y >= 0: the cut sides are
    ``symmetry_x`` (x = 0) and ``symmetry_y`` (y = 0); ``elements`` still counts the whole Lx.
    """
    planes_cut = symmetry_planes(symmetry)
    if "z" in planes_cut:
        raise ValueError("symmetry: 'z' is not a symmetry plane of a plate; allowed: x, y")
    h, n = _size(size, elements, Lx)
    x0, y0 = (0.0 if "x" in planes_cut else -Lx / 2), (0.0 if "y" in planes_cut else -Ly / 2)
    nx = None if n is None else max(1, round(n * (Lx / 2 - x0) / Lx))
    counts = (nx, max(1, round(n * (Ly / 2 - y0) / Lx))) if (n is not None and structured) \
        else None
    names = ("symmetry_y" if "y" in planes_cut else "bottom", "right", "top",
             "symmetry_x" if "x" in planes_cut else "left")
    build = _rectangle(x0, Lx / 2, y0, Ly / 2, h, names, counts)
    msh, tags, groups, params = _generate(build, plane_map, comm, distortion=distortion)
    planes = {name: normal for name, normal in zip(names, (E_Y, E_X, E_Y, E_X), strict=True)}
    return SurfaceMesh(msh, tags, groups, params, plane_map, planes, "rectangular_plate",
                       {"Lx": Lx, "Ly": Ly, "size": h})


def strip(L: float, b: float, size=None, elements=None, comm=MPI.COMM_WORLD,
          distortion: Distortion | None = None) -> SurfaceMesh:
    """Strip [0, L] x [0, b] (cantilever): ``root`` at x = 0, ``tip`` at x = L."""
    h, n = _size(size, elements, L)
    counts = (n, max(1, round(n * b / L))) if n is not None else None
    build = _rectangle(0, L, 0, b, h, ("side0", "tip", "side1", "root"), counts)
    msh, tags, groups, params = _generate(build, plane_map, comm, distortion=distortion)
    planes = {"root": E_X, "tip": E_X, "side0": E_Y, "side1": E_Y}
    return SurfaceMesh(msh, tags, groups, params, plane_map, planes, "strip", {"L": L, "b": b})


def circular_plate(radius: float, size=None, elements=None, comm=MPI.COMM_WORLD,
                   quarter: bool = False, distortion: Distortion | None = None,
                   symmetry: tuple[str, ...] = ()) -> SurfaceMesh:
    """Disk of ``radius`` in z = 0 (``elements`` across the radius); boundary ``edge`` (and
    ``symmetry_x`` / ``symmetry_y`` for a half or quarter model, see :func:`_sector`)."""
    h, _ = _size(size, elements, radius)
    build, planes = _disk_model(radius, h, symmetry_planes(symmetry, quarter), "edge")
    msh, tags, groups, params = _generate(build, plane_map, comm, distortion=distortion)
    return SurfaceMesh(msh, tags, groups, params, plane_map, planes, "circular_plate",
                       {"radius": radius}, snap={"edge": radial_snap(radius)})


def spherical_cap(R: float, a: float, size=None, elements=None, comm=MPI.COMM_WORLD,
                  quarter: bool = False, distortion: Distortion | None = None,
                  symmetry: tuple[str, ...] = ()) -> SurfaceMesh:
    """Cap of a sphere of radius R over a base of radius a; apex at the origin, normal out.

    ``elements`` counts elements along the meridian; boundary ``edge`` (and ``symmetry_x``,
    ``symmetry_y`` for the quarter model).
    """
    if not 0 < a <= R:
        raise ValueError("spherical_cap: need 0 < a <= R")
    arclength = R * np.arcsin(a / R)
    h, _ = _size(size, elements, arclength)
    build, planes = _disk_model(arclength, h, symmetry_planes(symmetry, quarter), "edge")
    phi = sphere_map(R)
    msh, tags, groups, params = _generate(build, phi, comm, distortion=distortion)
    return SurfaceMesh(msh, tags, groups, params, phi, planes, "spherical_cap",
                       {"R": R, "a": a, "rise": R - np.sqrt(R**2 - a**2)},
                       snap={"edge": radial_snap(arclength)})


def hemisphere(R: float, hole: float = 0.0, size=None, elements=None, comm=MPI.COMM_WORLD,
               quarter: bool = False, distortion: Distortion | None = None,
               symmetry: tuple[str, ...] = ()) -> SurfaceMesh:
    """Hemisphere of radius R (centre at (0, 0, -R), pole at the origin), with a polar hole of
    half angle ``hole`` degrees; boundaries ``equator``, ``hole``, and for a half or quarter
    model ``symmetry_y`` (on y = 0) and/or ``symmetry_x`` (on x = 0)."""
    arclength = R * np.pi / 2
    h, _ = _size(size, elements, arclength)
    inner = R * np.radians(hole)
    build, planes = _disk_model(arclength, h, symmetry_planes(symmetry, quarter), "equator",
                                inner=inner)
    phi = sphere_map(R)
    msh, tags, groups, params = _generate(build, phi, comm, distortion=distortion)
    snap = {"equator": radial_snap(arclength)}
    if inner > 0:
        snap["hole"] = radial_snap(inner)
    return SurfaceMesh(msh, tags, groups, params, phi, planes, "hemisphere",
                       {"R": R, "hole": hole}, snap=snap)


def cylinder(R: float, L: float, angle: float = 360.0, size=None, elements=None,
             comm=MPI.COMM_WORLD, structured: bool = True,
             distortion: Distortion | None = None,
             symmetry: tuple[str, ...] = ()) -> SurfaceMesh:
    """Cylinder (angle 360) or panel of ``angle`` degrees, axis x, x in [-L/2, L/2], symmetric
    about the crown (y = 0, z = R), normal outward. Boundaries ``end0`` / ``end1`` (x = -+L/2)
    and, for a panel, ``edge0`` / ``edge1`` (the straight edges at -+angle/2). ``elements``
    counts elements along the whole length.

    ``symmetry`` cuts the model by coordinate planes: ``"x"`` keeps x >= 0 (``symmetry_x`` at
    x = 0, ``end`` at x = L/2), ``"y"`` keeps y >= 0 (``symmetry_y`` on the crown generator, the
    other straight edge ``edge``, or ``symmetry_y`` too on a closed cylinder), ``"z"`` (closed
    cylinder only) keeps z >= 0 (``symmetry_z`` on the generators at y = -+R). All three: an
    octant, e.g. of the pinched cylinder.
    """
    planes_cut = symmetry_planes(symmetry)
    full = angle >= 360.0
    if "z" in planes_cut and not full:
        raise ValueError("symmetry: 'z' needs a closed cylinder (angle = 360): a panel centred "
                         "on its crown is not symmetric about z = 0")
    half = R * np.radians(min(angle, 360.0)) / 2
    t0 = 0.0 if "y" in planes_cut else -half
    t1 = half
    if "z" in planes_cut:
        t0, t1 = max(t0, -np.pi * R / 2), np.pi * R / 2
    x0 = 0.0 if "x" in planes_cut else -L / 2
    closed = full and not ({"y", "z"} & set(planes_cut))
    h, n = _size(size, elements, L)
    counts = None
    if closed or (n is not None and structured):  # a closed seam needs matching nodes
        along = n or max(1, round(L / h))
        if x0 == 0.0:
            along = max(1, round(along / 2))
        counts = (along, max(1 if not closed else 3, round((t1 - t0) / h)))

    def side(t):  # name and plane normal of the straight edge at arclength t from the crown
        if "z" in planes_cut and np.isclose(abs(t), np.pi * R / 2):
            return "symmetry_z", E_Z
        if "y" in planes_cut and (t == 0.0 or (full and np.isclose(t, np.pi * R))):
            return "symmetry_y", E_Y
        theta = t / R  # the plane through the axis at azimuth theta
        normal = np.array([0.0, np.cos(theta), -np.sin(theta)])
        if "y" in planes_cut:
            return "edge", normal
        return ("edge0" if t < 0 else "edge1"), normal

    names = [side(t0)[0], "end" if x0 == 0.0 else "end1", side(t1)[0],
             "symmetry_x" if x0 == 0.0 else "end0"]
    planes = {names[1]: E_X, names[3]: E_X, side(t0)[0]: side(t0)[1], side(t1)[0]: side(t1)[1]}
    if closed:
        names[0] = names[2] = None
        planes = {names[1]: E_X, names[3]: E_X}
    # parameters (t, x) would put t first; keep (x, t) and order sides (t = t0 first)
    build = _rectangle(x0, L / 2, t0, t1, h, tuple(names), counts)
    phi = cylinder_map(R)
    msh, tags, groups, params = _generate(build, phi, comm, merge=closed, distortion=distortion)
    return SurfaceMesh(msh, tags, groups, params, phi, planes, "cylinder",
                       {"R": R, "L": L, "angle": angle, "symmetry": planes_cut})


def scordelis_lo(R: float = 25.0, L: float = 50.0, angle: float = 40.0, size=None,
                 elements=None, comm=MPI.COMM_WORLD, quarter: bool = True,
                 distortion: Distortion | None = None) -> SurfaceMesh:
    """Scordelis–Lo roof: cylinder panel, axis x, half angle ``angle`` degrees.

    Quarter model (default) x in [0, L/2], t in [0, R angle]: ``symmetry_x`` (x = 0),
    ``symmetry_y`` (crown, y = 0), ``diaphragm`` (x = L/2), ``free`` (the straight edge).
    Full model: ``diaphragm0``/``diaphragm1`` and ``free0``/``free1``. ``elements`` counts
    elements along x of the quarter (or of the whole roof).
    """
    half = R * np.radians(angle)
    if quarter:
        h, n = _size(size, elements, L / 2)
        counts = (n, max(1, round(half / h))) if n is not None else None
        build = _rectangle(0, L / 2, 0, half, h, ("symmetry_y", "diaphragm", "free", "symmetry_x"),
                           counts)
        # the straight edge lies in the plane through the axis at ``angle`` (normal
        # (0, cos, -sin)): a coordinate plane at 90 or 180 degrees, where it can be given
        # ``symmetry`` (an octant or a quarter of a closed cylinder; the ``cylinder`` kind
        # with ``symmetry`` names those edges for what they are)
        a = np.radians(angle)
        planes = {"symmetry_x": E_X, "symmetry_y": E_Y, "diaphragm": E_X,
                  "free": np.array([0.0, np.cos(a), -np.sin(a)])}
    else:
        h, n = _size(size, elements, L)
        counts = (n, max(1, round(2 * half / h))) if n is not None else None
        build = _rectangle(-L / 2, L / 2, -half, half, h,
                           ("free0", "diaphragm1", "free1", "diaphragm0"), counts)
        planes = {"diaphragm0": E_X, "diaphragm1": E_X}
    phi = cylinder_map(R)
    msh, tags, groups, params = _generate(build, phi, comm, distortion=distortion)
    return SurfaceMesh(msh, tags, groups, params, phi, planes, "scordelis_lo",
                       {"R": R, "L": L, "angle": angle, "quarter": quarter})


def slit_annulus(inner: float = 6.0, outer: float = 10.0, size=None, elements=None,
                 comm=MPI.COMM_WORLD, distortion: Distortion | None = None) -> SurfaceMesh:
    """Annular plate in z = 0 slit along theta = 0: ``slit0`` (theta = 0, usually clamped)
    and ``slit1`` (theta = 2 pi, loaded), ``inner`` and ``outer`` rims. ``elements`` counts
    elements across the width."""
    width = outer - inner
    h, n = _size(size, elements, width)
    mean = 0.5 * (inner + outer)
    counts = (n, max(4, round(2 * np.pi * mean / h))) if n is not None else None
    # parameters (r, theta): theta scaled back by the mean radius for an isotropic size
    build = _rectangle(inner, outer, 0, 2 * np.pi * mean, h,
                       ("slit0", "outer", "slit1", "inner"), counts)

    def phi(xi):
        return polar_map(np.vstack([xi[0], xi[1] / mean]))

    msh, tags, groups, params = _generate(build, phi, comm, distortion=distortion)
    return SurfaceMesh(msh, tags, groups, params, phi, {}, "slit_annulus",
                       {"inner": inner, "outer": outer})


def from_gmsh(path: str, comm=MPI.COMM_WORLD, size: float | None = None) -> SurfaceMesh:
    """A user ``.geo`` (meshed in 2D here, ``size`` as the maximum element size) or ``.msh``
    file; its physical curves (with names) are the boundaries. The reference surface is the
    quadratic one of second-order triangles (``Mesh.ElementOrder = 2``: gmsh places the
    mid-edge nodes on its geometry), else the P1 mesh itself (flat facets, curvature carried by
    the reference kinks)."""

    def build(gmsh):
        gmsh.open(str(path))
        if str(path).endswith(".geo"):
            if size is not None:
                gmsh.option.setNumber("Mesh.MeshSizeMax", size)
            gmsh.model.mesh.generate(2)

    msh, tags, groups, nodes = _generate(build, None, comm)
    return SurfaceMesh(msh, tags, groups, None, None, {}, "gmsh", {"file": str(path)},
                       nodes=nodes)


#: scene ``[geometry] kind`` -> (generator, its keyword parameters)
def generate(kind: str, parameters: dict, size=None, elements=None,
             comm: MPI.Comm = MPI.COMM_WORLD, distortion: Distortion | None = None) -> SurfaceMesh:
    """Mesh the geometry ``kind`` with the given scene parameters (unknown keys ignored);
    ``distortion`` perturbs the interior vertices (built-in kinds only)."""
    if kind == "spherical_cap" and parameters.get("a") is None:
        raise ValueError("spherical_cap: give the base radius 'a' (resolve 'lambda' first)")
    spec = SURFACES.get(kind)
    if spec is None:
        raise ValueError(f"unknown surface geometry {kind!r}; known: {', '.join(SURFACES)}")
    generator, keys = globals()[spec.generator], spec.takes
    kwargs = {k: parameters[k] for k in keys if parameters.get(k) is not None}
    if kind == "gmsh":
        if distortion is not None and distortion.fraction > 0:
            raise ValueError("mesh.distortion: only for the built-in geometries (a gmsh file "
                             "has no exact parametrisation to keep the nodes on)")
        return generator(kwargs["path"], comm=comm, size=size)
    return generator(**kwargs, size=size, elements=elements, comm=comm, distortion=distortion)
