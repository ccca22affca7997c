"""Surface model: Kirchhoff–Love shells on triangles in 3D with a C0 interior penalty.

The computational mesh is an affine (P1) triangle mesh embedded in 3D; the surface
coordinates ``xi^alpha`` of a cell are its reference-cell coordinates, with the constant
Jacobian ``J = dp/dxi`` of the flat cell (NOTES: derivatives of a curved mesh geometry cannot
be differentiated for the tangent). The reference surface is a vector Lagrange field ``X`` of
degree p interpolated from the exact surface, the displacement ``u`` lives in the same space,
and a placement ``x = X + u`` has

* tangents ``a_alpha = grad(x) J_alpha`` (seed section 3);
* second derivatives ``x_{,alpha beta} = grad(grad(x)) : (J_alpha (x) J_beta)``;
* normal ``n = a_1 x a_2 / |a_1 x a_2|`` (eq. (15));
* the outward conormal of a cell at an edge: with the flat cell's unit normal ``N_flat`` and
  outward facet normal ``n_flat``, the edge tangent ``tau = N_flat x n_flat`` (oriented by the
  cell itself, so every restriction is consistent whatever the facet's own orientation) maps
  to ``t = grad(x) tau`` and ``nu = t x n / |t|``.

The reference state is strain-free by construction (the same formulas at ``u = 0``). All
energy terms come from :mod:`fenics_kl.terms`, written once on the protocol of
:mod:`fenics_kl.models.base`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI
from petsc4py import PETSc

from fenics_kl import compat
from fenics_kl.geometry.surfaces import Distortion, SurfaceMesh, generate
from fenics_kl.models.assembly import assemble_model, quadrature_degree
from fenics_kl.models.base import BoundaryConditions, EdgeSet, SurfaceFrame
from fenics_kl.models.problem import ShellModel
from fenics_kl.scene import SceneError
from fenics_kl.terms import loads as load_terms

CONDITIONS = ("clamped", "simply_supported", "symmetry", "diaphragm", "free")
#: subdomain ids of the weak rotation conditions (symmetry: + axis of the plane normal)
CLAMPED_TAG, SYMMETRY_TAG, LINE_TAG = 1, 10, 100


@dataclass
class SurfaceDiscretisation:
    """:class:`fenics_kl.models.base.ShellDiscretisation` on triangles in 3D."""

    mesh: dmesh.Mesh
    V: fem.FunctionSpace
    X: fem.Function
    dx: ufl.Measure
    area_density: ufl.core.expr.Expr
    interior_edges: EdgeSet
    surface: SurfaceMesh
    degree: int
    quadrature_degree: int
    timings: dict = field(default_factory=dict)
    condition_tags: dmesh.MeshTags | None = None

    # -- flat-cell geometry (constant per affine cell) ------------------------------------
    @property
    def jacobian(self) -> ufl.core.expr.Expr:
        return ufl.Jacobian(self.mesh)

    @property
    def flat_area_factor(self) -> ufl.core.expr.Expr:
        """``|J_1 x J_2|``: flat area per unit reference-cell area."""
        J = self.jacobian
        c = ufl.cross(J[:, 0], J[:, 1])
        return ufl.sqrt(ufl.dot(c, c))

    @property
    def flat_edge_tangent(self) -> ufl.core.expr.Expr:
        """Unit tangent ``N_flat x n_flat`` of a cell's facet, counter-clockwise about the cell."""
        J = self.jacobian
        normal = ufl.cross(J[:, 0], J[:, 1]) / self.flat_area_factor
        return ufl.cross(normal, ufl.FacetNormal(self.mesh))

    # -- ShellDiscretisation ---------------------------------------------------------------
    def position(self, u):
        return self.X + u

    @staticmethod
    def embed(w):
        return w

    def frame(self, x) -> SurfaceFrame:
        J = self.jacobian
        G = ufl.grad(x)
        H = ufl.grad(G)
        i, j, k = ufl.indices(3)
        tangents = tuple(ufl.as_vector(G[k, i] * J[i, a], k) for a in range(2))
        second = tuple(
            tuple(ufl.as_vector(H[k, i, j] * J[i, a] * J[j, b], k) for b in range(2))
            for a in range(2)
        )
        c = ufl.cross(tangents[0], tangents[1])
        return SurfaceFrame(tangents, second, c / ufl.sqrt(ufl.dot(c, c)))

    def outward_conormal(self, x):
        t = ufl.grad(x) * self.flat_edge_tangent
        return ufl.cross(t, self.frame(x).normal) / ufl.sqrt(ufl.dot(t, t))

    def enclosed_volume(self, x):
        """``(1/3) x . (a_1 x a_2)`` per flat area: its variation is ``int n . dx dA`` (eq. (62))
        plus ``(1/3) int_boundary (x x dx) . t dl``, which vanishes where the displacement is
        prescribed and on symmetry planes through the origin, but not on a free edge: there a
        follower pressure from this potential is not the pure normal pressure (use ``dead``
        or close the surface)."""
        a1, a2 = self.frame(x).tangents
        return ufl.dot(x, ufl.cross(a1, a2)) / (3 * self.flat_area_factor)

    # -- boundaries ------------------------------------------------------------------------
    def edge_density(self):
        """Reference edge length per flat edge length."""
        t = ufl.grad(self.X) * self.flat_edge_tangent
        return ufl.sqrt(ufl.dot(t, t))

    def cell_size(self):
        """Reference size of a cell, the penalty scale ``h_E``."""
        return ufl.sqrt(self.area_density) * ufl.CellDiameter(self.mesh)

    def edge(self, name: str) -> EdgeSet:
        """A named boundary as an :class:`EdgeSet` (``ds`` of its facet tag)."""
        return self.edges([self.surface.boundaries[name]])

    def edges(self, tags: list[int]) -> EdgeSet:
        """Boundary facets of several tags as one :class:`EdgeSet` (a single integral)."""
        ds = ufl.Measure(
            "ds", domain=self.mesh, subdomain_data=self.surface.facet_tags,
            metadata=compat.quadrature_metadata(self.quadrature_degree),
        )(tuple(tags) if len(tags) > 1 else tags[0])
        return EdgeSet(measure=ds, density=self.edge_density(), size=self.cell_size())

    def tag_conditions(self, groups: dict[int, np.ndarray]) -> None:
        """Tag boundary facets by *condition* (fixed ids, e.g. :data:`CLAMPED_TAG`) instead of
        by name: a condition then integrates over the same subdomain id in every scene, so its
        kernels are shared by all geometries (one JIT compilation). One tags object serves all
        ``ds`` integrals (dolfinx takes one subdomain data per integral type)."""
        facets = [np.asarray(f, dtype=np.int32) for f in groups.values()]
        values = [np.full(f.size, t, np.int32) for t, f in zip(groups, facets, strict=True)]
        facets = np.concatenate(facets) if facets else np.zeros(0, np.int32)
        values = np.concatenate(values) if values else np.zeros(0, np.int32)
        unique, index = np.unique(facets, return_index=True)
        if unique.size < facets.size:
            raise ValueError("a boundary facet carries two conditions or loads (e.g. a line "
                             "load on a clamped or symmetry edge)")
        self.condition_tags = dmesh.meshtags(self.mesh, self.mesh.topology.dim - 1, unique,
                                             values[index])

    def tagged_edge(self, tag: int) -> EdgeSet:
        """The facets of a condition tag (see :meth:`tag_conditions`) as an :class:`EdgeSet`."""
        ds = ufl.Measure(
            "ds", domain=self.mesh, subdomain_data=self.condition_tags,
            metadata=compat.quadrature_metadata(self.quadrature_degree),
        )(tag)
        return EdgeSet(measure=ds, density=self.edge_density(), size=self.cell_size())

    def reference_area(self) -> float:
        form = fem.form(self.area_density * self.dx)
        return self.mesh.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)


def build_surface_discretisation(
    surface: SurfaceMesh, degree: int = 2, quadrature_degree: int | None = None
) -> SurfaceDiscretisation:
    """Displacement space P_p (3 components) and the exact reference field ``X`` in it.

    The quadrature degree (default ``max(2p - 2, 2)``, see
    :func:`fenics_kl.models.assembly.quadrature_degree`) is attached to every measure of the
    discretisation as integral metadata (:func:`fenics_kl.compat.with_quadrature_degree`):
    FFCx ignores the form compiler option ``quadrature_degree`` and would otherwise estimate
    about 14 for these energies (53 points per triangle).
    """
    msh = surface.mesh
    quadrature_degree = int(quadrature_degree or max(2 * degree - 2, 2))
    metadata = compat.quadrature_metadata(quadrature_degree)
    start = time.perf_counter()
    element = basix.ufl.element("Lagrange", msh.basix_cell(), degree, shape=(3,))
    V = fem.functionspace(msh, element)
    X = fem.Function(V, name="reference")
    if surface.surface_map is not None and surface.parameters is not None:
        xi = fem.Function(V)
        xi.interpolate(surface.parameters)  # parameters of the dof points (cell by cell)
        values = xi.x.array.reshape(-1, 3)
        for name, snap in surface.snap.items():
            nodes = fem.locate_dofs_topological(V, msh.topology.dim - 1, surface.facets(name))
            values[nodes, :2] = snap(values[nodes, :2].T).T
        X.x.array[:] = surface.surface_map(values[:, :2].T).T.ravel()
    elif surface.nodes is not None:
        X.interpolate(surface.nodes)  # gmsh's second-order nodes (exact for degree >= 2)
    else:
        X.interpolate(lambda p: p)
    X.x.scatter_forward()
    J = ufl.Jacobian(msh)
    flat = ufl.cross(J[:, 0], J[:, 1])
    grad_X = ufl.grad(X)
    A1, A2 = grad_X * J[:, 0], grad_X * J[:, 1]
    reference = ufl.cross(A1, A2)
    area_density = ufl.sqrt(ufl.dot(reference, reference)) / ufl.sqrt(ufl.dot(flat, flat))
    disc = SurfaceDiscretisation(
        mesh=msh, V=V, X=X, dx=ufl.Measure("dx", domain=msh, metadata=metadata),
        area_density=area_density, interior_edges=None, surface=surface, degree=degree,
        quadrature_degree=quadrature_degree,
    )
    size = disc.cell_size()
    disc.interior_edges = EdgeSet(
        measure=ufl.Measure("dS", domain=msh, metadata=metadata),
        density=disc.edge_density()("+"),
        size=0.5 * (size("+") + size("-")),
    )
    disc.timings["discretisation"] = time.perf_counter() - start
    return disc


# -- boundary conditions ---------------------------------------------------------------------
def _axis(normal: np.ndarray, name: str) -> int:
    k = int(np.argmax(np.abs(normal)))
    if not np.isclose(abs(normal[k]), 1.0):
        raise ValueError(f"boundary {name!r}: the plane normal must be a coordinate axis")
    return k


def boundary_conditions(
    disc: SurfaceDiscretisation, conditions: dict[str, str], loaded: tuple[str, ...] = ()
) -> BoundaryConditions:
    """Dirichlet conditions and weak rotation conditions of named boundaries.

    * ``clamped``: ``u = 0`` and the conormal kept (Nitsche kink term);
    * ``simply_supported`` (hinged): ``u = 0``, rotation free;
    * ``symmetry``: ``u . m = 0`` for the plane normal ``m`` plus the mirror kink term;
    * ``diaphragm``: rigid in its own plane (the two components normal to ``m`` vanish);
    * ``free``: nothing.

    ``loaded`` names the boundaries that carry line loads or edge moments; they are tagged
    ``LINE_TAG + i`` (their position in ``loaded``) together with the conditions, see
    :meth:`SurfaceDiscretisation.tag_conditions`.
    """
    V, surface = disc.V, disc.surface
    fdim = disc.mesh.topology.dim - 1
    bcs = BoundaryConditions()
    clamped: list[np.ndarray] = []
    symmetry: dict[int, list[np.ndarray]] = {}
    for name, condition in conditions.items():
        if condition not in CONDITIONS:
            raise ValueError(f"boundary {name!r}: unknown condition {condition!r}")
        if condition == "free":
            continue
        facets = surface.facets(name)
        components: list[int]
        if condition in ("clamped", "simply_supported"):
            components = [0, 1, 2]
        else:
            if name not in surface.planes:
                raise ValueError(f"boundary {name!r} is not planar: {condition} is not available")
            k = _axis(surface.planes[name], name)
            components = [k] if condition == "symmetry" else [c for c in range(3) if c != k]
        for c in components:
            dofs = fem.locate_dofs_topological(V.sub(c), fdim, facets)
            bcs.dirichlet.append(fem.dirichletbc(PETSc.ScalarType(0), dofs, V.sub(c)))
        if condition == "clamped":
            clamped.append(facets)
        elif condition == "symmetry":
            symmetry.setdefault(k, []).append(facets)
    # one edge set (one integral, one kernel) per kind of condition, on fixed ids
    groups = {}
    if clamped:
        groups[CLAMPED_TAG] = np.concatenate(clamped)
    for k, facets in symmetry.items():
        groups[SYMMETRY_TAG + k] = np.concatenate(facets)
    for i, name in enumerate(loaded):
        groups[LINE_TAG + i] = surface.facets(name)
    disc.tag_conditions(groups)
    if clamped:
        bcs.clamped_edges.append(disc.tagged_edge(CLAMPED_TAG))
    for k in sorted(symmetry):
        plane = ufl.as_vector([1.0 if c == k else 0.0 for c in range(3)])
        bcs.symmetry_edges.append((disc.tagged_edge(SYMMETRY_TAG + k), plane))
    return bcs


def point_load_dofs(V: fem.FunctionSpace, position, force) -> tuple[np.ndarray, np.ndarray]:
    """Local dof indices (unrolled) and values of a force at the dof node nearest ``position``.

    Only the owning process of the nearest node returns dofs (others return empty arrays).
    """
    comm = V.mesh.comm
    owned = V.dofmap.index_map.size_local
    coordinates = V.tabulate_dof_coordinates()[:owned]
    distance = np.linalg.norm(coordinates - np.asarray(position, dtype=float), axis=1)
    local = int(np.argmin(distance)) if owned else -1
    best = distance[local] if owned else np.inf
    winner = comm.allreduce((best, comm.rank), op=MPI.MINLOC)[1]
    if comm.rank != winner:
        return np.zeros(0, dtype=np.int32), np.zeros(0)
    bs = V.dofmap.index_map_bs
    return (local * bs + np.arange(bs)).astype(np.int32), np.asarray(force, dtype=float)


#: how far from the mesh node that carries it a point load may lie: this fraction of the size
#: (largest vertex distance) of the cells around that node
POINT_LOAD_TOLERANCE = 0.01


def check_point_load(V: fem.FunctionSpace, position, force, dirichlet, where: str) -> None:
    """Refuse (:class:`SceneError`, ``where`` naming the load entry) a point load farther than
    :data:`POINT_LOAD_TOLERANCE` times the local cell size from the nearest dof node (over all
    ranks), or with a force component on a displacement the boundary conditions fix there (it
    would vanish)."""
    comm = V.mesh.comm
    owned = V.dofmap.index_map.size_local
    coordinates = V.tabulate_dof_coordinates()[:owned]
    distance = np.linalg.norm(coordinates - np.asarray(position, dtype=float), axis=1)
    local = int(np.argmin(distance)) if owned else -1
    best = distance[local] if owned else np.inf
    winner = comm.allreduce((best, comm.rank), op=MPI.MINLOC)[1]
    found = None
    if comm.rank == winner:
        cells = np.flatnonzero((V.dofmap.list == local).any(axis=1))
        corners = V.mesh.geometry.x[V.mesh.geometry.dofmap[cells]]  # (cells, nodes, 3)
        size = float(np.linalg.norm(corners[:, :, None] - corners[:, None], axis=-1).max())
        bs = V.dofmap.index_map_bs
        fixed = sorted({int(d) - local * bs for bc in dirichlet for d in bc.dof_indices()[0]
                        if local * bs <= d < (local + 1) * bs})
        found = (float(best), coordinates[local].tolist(), size, fixed)
    distance, node, size, fixed = comm.bcast(found, root=winner)
    node_text = "[" + ", ".join(f"{c:.6g}" for c in node) + "]"
    tolerance = POINT_LOAD_TOLERANCE * size
    if distance > tolerance:
        raise SceneError(f"{where}.position: {list(position)} is {distance:.4g} from the nearest "
                         f"mesh node {node_text}; a point load acts at a node and must lie "
                         f"within {tolerance:.3g} of it ({POINT_LOAD_TOLERANCE:g} x the cell "
                         f"size {size:.3g} there)")
    lost = [c for c in fixed if force[c] != 0.0]
    if lost:
        effect = ("vanish" if all(force[c] == 0.0 for c in range(len(force)) if c not in lost)
                  else f"lose its {', '.join('xyz'[c] for c in lost)} component")
        raise SceneError(f"{where}.force: the node {node_text} has its "
                         f"{', '.join('xyz'[c] for c in fixed)} displacement fixed by the "
                         f"boundary conditions; the force {list(force)} would {effect} there")


# -- the model from a scene -------------------------------------------------------------------
def build_model(scene, comm: MPI.Comm = MPI.COMM_WORLD) -> ShellModel:
    """The surface :class:`ShellModel` of a validated scene (``fenics_kl.scene``): mesh,
    discretisation and boundary conditions here, the energy terms in
    :func:`fenics_kl.models.assembly.assemble_model` (shared with the meridian model)."""
    mesh_options = scene.mesh
    degree = mesh_options["degree"]
    try:
        distortion = Distortion(mesh_options["distortion"], mesh_options["seed"])
        surface = generate(scene.geometry["kind"], scene.geometry, size=mesh_options["size"],
                           elements=mesh_options["elements"], comm=comm, distortion=distortion)
    except Exception as error:  # gmsh and the mesh checks: bad geometry is bad input
        raise SceneError(f"{scene.path}: geometry: {str(error).strip()}") from None
    for name in scene.boundary:
        if name not in surface.boundaries:
            raise SceneError(
                f"{scene.path}: boundary.{name}: not a boundary of the mesh; its boundaries are "
                f"{', '.join(surface.boundaries)}"
            )
    disc = build_surface_discretisation(surface, degree, quadrature_degree(scene))
    # boundaries with line loads or edge moments, tagged LINE_TAG + i (line loads first, so a
    # scene without moments keeps its tags and compiled forms)
    edge_loads = scene.loads.get("line", []) + scene.loads.get("moment", [])
    loaded = tuple(dict.fromkeys(entry["boundary"] for entry in edge_loads))
    conditions = boundary_conditions(disc, dict(scene.boundary), loaded)
    log = [f"{name}: {condition}" for name, condition in scene.boundary.items()]

    def point_load(entry, u, force):
        index = next(i for i, e in enumerate(scene.loads["point"]) if e is entry)
        check_point_load(disc.V, entry["position"], entry["force"], conditions.dirichlet,
                         f"{scene.path}: loads.point[{index}]")
        return point_load_dofs(disc.V, entry["position"], force)

    def line_load(entry, u, force):
        edges = disc.tagged_edge(LINE_TAG + loaded.index(entry["boundary"]))
        return load_terms.line_force_potential(disc, u, force, edges.measure, edges.density)

    def moment_edge(entry):
        return disc.tagged_edge(LINE_TAG + loaded.index(entry["boundary"]))

    model = assemble_model(scene, disc, conditions, log, point_load, line_load, moment_edge)
    model.probes = [surface_probe(scene, name, spec, disc) for name, spec in scene.probes.items()]
    return model


def surface_probe(scene, name: str, spec: dict, disc: SurfaceDiscretisation):
    """Probe at a reference point ``[x, y, z]`` of the shell (a mesh point, or within a cell)."""
    from fenics_kl.output.probes import make_probe
    from fenics_kl.scene import SceneError

    where = f"{scene.path}: probes.{name}"
    if len(spec["point"]) != 3:
        raise SceneError(f"{where}.point: the surface model takes [x, y, z]")
    axes = {"ux": 0, "uy": 1, "uz": 2}
    if spec["component"] not in axes:
        raise SceneError(f"{where}.component: the surface model has ux, uy, uz")
    weights = np.eye(3)[axes[spec["component"]]]
    return make_probe(scene.path, name, spec, disc.mesh, spec["point"], weights)


