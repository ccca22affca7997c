"""Probes: a displacement component at a reference point, evaluated MPI-safely."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dolfinx import fem, geometry
from mpi4py import MPI

from fenics_kl.schema import SceneError


@dataclass
class Probe:
    name: str
    cell: int  # local cell containing the point, -1 on ranks that do not own it
    point: np.ndarray  # mesh coordinates (3,)
    weights: np.ndarray  # component weights on the model's displacement components
    scale: float

    def value(self, u: fem.Function) -> float:
        comm = u.function_space.mesh.comm
        local = np.inf
        if self.cell >= 0:
            values = u.eval(self.point.reshape(1, 3), np.array([self.cell], dtype=np.int32))
            local = float(np.dot(self.weights, values))
        owner = comm.allreduce(comm.rank if self.cell >= 0 else comm.size, op=MPI.MIN)
        return self.scale * comm.bcast(local, root=owner) + 0.0  # no "-0.0" in the results


def probe_gradient(probe: Probe, u: fem.Function):
    """The vector ``c`` with ``c . u = probe.value(u)`` for every ``u`` of ``u``'s space (the
    probe is linear in the displacement): the probe of each basis function of the cell that
    holds the point, assembled like a load vector (ghost contributions added to their owners).
    Collective; ``u`` is left unchanged."""
    from dolfinx.la import InsertMode

    V = u.function_space
    saved = u.x.array.copy()
    gradient = fem.Function(V)
    if probe.cell >= 0:
        bs = V.dofmap.index_map_bs
        cells = np.array([probe.cell], dtype=np.int32)
        for dof in V.dofmap.cell_dofs(probe.cell):
            for k in range(bs):
                u.x.array[:] = 0.0
                u.x.array[dof * bs + k] = 1.0
                values = u.eval(probe.point.reshape(1, 3), cells)
                gradient.x.array[dof * bs + k] = probe.scale * float(np.dot(probe.weights, values))
    u.x.array[:] = saved
    gradient.x.scatter_reverse(InsertMode.add)
    return gradient.x.petsc_vec.copy()


def locate(mesh, point: np.ndarray, tolerance: float) -> int:
    """Local cell containing ``point`` (mesh coordinates), -1 if not on this rank."""
    tree = geometry.bb_tree(mesh, mesh.topology.dim)
    candidates = geometry.compute_collisions_points(tree, point.reshape(1, 3))
    cells = geometry.compute_colliding_cells(mesh, candidates, point.reshape(1, 3))
    found = cells.links(0)
    owned = mesh.topology.index_map(mesh.topology.dim).size_local
    found = [c for c in found if c < owned]
    if found:
        return int(found[0])
    if tolerance > 0:  # a point just off a curved surface's flat cells: nearest cell
        midpoint_tree = geometry.create_midpoint_tree(
            mesh, mesh.topology.dim, np.arange(owned, dtype=np.int32)
        )
        cell = geometry.compute_closest_entity(tree, midpoint_tree, mesh, point.reshape(1, 3))[0]
        if cell >= 0:
            distance = geometry.compute_distance_gjk(
                mesh.geometry.x[mesh.geometry.dofmap[cell]], point
            )
            if np.linalg.norm(distance) <= tolerance:
                return int(cell)
    return -1


def make_probe(scene_path: str, name: str, spec: dict, mesh, point, weights) -> Probe:
    """A probe at mesh coordinates ``point``; refuses a point outside the shell."""
    point = np.zeros(3) + np.pad(np.asarray(point, float), (0, 3 - len(point)))
    cell = locate(mesh, point, tolerance=1e-8 * max(1.0, float(np.abs(mesh.geometry.x).max())))
    if mesh.comm.allreduce(1 if cell >= 0 else 0) == 0:
        raise SceneError(
            f"{scene_path}: probes.{name}.point: {spec['point']} is not on the shell"
        )
    return Probe(name, cell, point, np.asarray(weights, float), spec["scale"])
