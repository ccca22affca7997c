"""The Kratos model both Kratos peers build (issue 14): a quarter of a circular cylinder
(axis x, crown on +z), x in [0, L/2] and theta in [0, phi] from the crown, N x N cells of
Kratos's thin corotational shells: Q4 (``ShellThinElementCorotational3D4N``, ANDES membrane
and DKQ bending) or T3 (``...3D3N``, ANDES; two triangles a cell, alternating diagonals).
Six DOFs a node (u, rotations), linear elastic plane stress through the thickness."""

from __future__ import annotations

import math

import KratosMultiphysics as KM  # noqa: N817  (the Kratos idiom)
import KratosMultiphysics.LinearSolversApplication  # registers the sparse_lu solver
import KratosMultiphysics.StructuralMechanicsApplication as SMA  # noqa: N817

ELEMENTS = {"T3": "ShellThinElementCorotational3D3N", "Q4": "ShellThinElementCorotational3D4N"}
DOFS = ((KM.DISPLACEMENT_X, KM.REACTION_X), (KM.DISPLACEMENT_Y, KM.REACTION_Y),
        (KM.DISPLACEMENT_Z, KM.REACTION_Z), (KM.ROTATION_X, KM.REACTION_MOMENT_X),
        (KM.ROTATION_Y, KM.REACTION_MOMENT_Y), (KM.ROTATION_Z, KM.REACTION_MOMENT_Z))


def quarter_cylinder(d: dict, kind: str, n: int):
    """(model, model part, node id of grid point (i, j), the cells' node lists)."""
    model = KM.Model()
    part = model.CreateModelPart("Shell")
    part.ProcessInfo[KM.DOMAIN_SIZE] = 3
    part.SetBufferSize(2)
    for variable in (KM.DISPLACEMENT, KM.ROTATION, KM.REACTION, KM.REACTION_MOMENT):
        part.AddNodalSolutionStepVariable(variable)

    def node_id(i: int, j: int) -> int:
        return j * (n + 1) + i + 1

    for j in range(n + 1):
        theta = d["phi"] * j / n
        for i in range(n + 1):
            part.CreateNewNode(node_id(i, j), 0.5 * d["L"] * i / n, d["R"] * math.sin(theta),
                               d["R"] * math.cos(theta))
    for dof, reaction in DOFS:
        KM.VariableUtils().AddDof(dof, reaction, part)
    properties = part.GetProperties()[1]
    properties.SetValue(KM.YOUNG_MODULUS, d["E"])
    properties.SetValue(KM.POISSON_RATIO, d["nu"])
    properties.SetValue(KM.THICKNESS, d["h"])
    properties.SetValue(KM.DENSITY, 1.0)
    properties.SetValue(KM.CONSTITUTIVE_LAW, SMA.LinearElasticPlaneStress2DLaw())
    cells = []
    for j in range(n):
        for i in range(n):
            a, b, c, e = node_id(i, j), node_id(i + 1, j), node_id(i + 1, j + 1), node_id(i, j + 1)
            if kind == "Q4":
                cells.append([a, b, c, e])
            elif (i + j) % 2 == 0:
                cells += [[a, b, c], [a, c, e]]
            else:
                cells += [[a, b, e], [b, c, e]]
    for number, cell in enumerate(cells, start=1):
        part.CreateNewElement(ELEMENTS[kind], number, cell, properties)
    return model, part, node_id, cells


def fix(node, variables) -> int:
    """Fix each variable once on ``node``; the number of DOFs fixed."""
    unique = list(dict.fromkeys(variables))
    for variable in unique:
        node.Fix(variable)
    return len(unique)


def theta(node) -> float:
    """The node's angle from the crown (reference position)."""
    return math.atan2(node.Y0, node.Z0)


def sparse_lu_builder():
    """Block builder-and-solver on Eigen's SparseLU (the wheels' direct solver)."""
    solver = KM.LinearSolverFactory().Create(KM.Parameters('{"solver_type": "sparse_lu"}'))
    return KM.ResidualBasedBlockBuilderAndSolver(solver)
