"""The one seam to the dolfinx / PETSc / UFL APIs that differ between the two toolchains.

fenics-kl runs on dolfinx 0.9 (Debian 13 trixie: petsc4py 3.22, UFL 2024.2) and on dolfinx
0.11 (Debian unstable: petsc4py 3.25, UFL 2026.1). Every call whose signature or meaning
changed between them goes through a function here, and the rest of the package (and the tests
and scripts) never touches those APIs directly. The version is read once, at import.

The changes handled (dolfinx's ChangeLog and sources of 0.10/0.11):

* ``dolfinx.mesh.create_mesh(comm, cells, x, e)`` became ``create_mesh(comm, cells, e, x)``,
  and ``create_cell_partitioner(mode)`` takes the most cells per facet;
* ``dolfinx.fem.petsc.create_vector`` takes a function space instead of a linear form;
* ``dolfinx.fem.petsc.assemble_matrix(..., diagonal=)`` became ``diag=``;
* ``FiniteElement.interpolation_points()`` became a property.

(The package reads gmsh models through gmsh's own API, not ``dolfinx.io.gmshio``, which
0.10 renamed ``dolfinx.io.gmsh``; every other dolfinx call it makes has the same meaning on
both versions: the assembly of vectors and matrices into given PETSc objects, lifting,
``set_bc``, ``Function.x.petsc_vec``, ``fem.Expression``, ``VTXWriter``.)

Not version-dependent, but kept here because they work around form-compiler behaviours of
both versions:

* FFCx reads the quadrature degree from each integral's metadata only, never from
  ``form_compiler_options`` (:func:`with_quadrature_degree`);
* UFL orders the operands of a sum or product of constants by their ``repr``, which ends with
  the constant's global count as a decimal string: constants numbered 9 and 10 sort as "10" <
  "9", so the same model built twice in one process can give a form of another signature and
  a new compilation (seen on Scordelis–Lo's second build; reproduced with ``a * b`` of two
  constants numbered 9 and 10). :func:`constant` zero-pads the count in the ``repr``: the
  order is then the numeric one, the one of every first build.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

#: (major, minor) of the dolfinx in use, read once
DOLFINX_VERSION: tuple[int, int] = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
#: the dolfinx 0.10+ API (Debian unstable's 0.11); False for 0.9 (Debian 13)
NEW_API: bool = DOLFINX_VERSION >= (0, 10)


def create_mesh(comm, cells: np.ndarray, x: np.ndarray, domain: ufl.Mesh,
                partitioner: Callable | None = None) -> dmesh.Mesh:
    """A mesh from cells (node indices) and node coordinates, with coordinate element
    ``domain`` (``dolfinx.mesh.create_mesh``; its argument order changed in 0.10)."""
    if NEW_API:
        return dmesh.create_mesh(comm, cells, domain, x, partitioner=partitioner)
    return dmesh.create_mesh(comm, cells, x, domain, partitioner=partitioner)


def shared_facet_partitioner() -> Callable:
    """A cell partitioner ghosting across facets (interior-facet integrals need it under MPI);
    since 0.10 ``create_cell_partitioner`` also takes the most cells a facet joins (2: the
    shells are non-branching manifolds)."""
    if NEW_API:
        return dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet, 2)
    return dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet)


def create_vector(form: fem.Form) -> PETSc.Vec:
    """A ghosted PETSc vector laid out like the linear form ``form``'s test space."""
    if NEW_API:
        return fem_petsc.create_vector(form.function_spaces[0])
    return fem_petsc.create_vector(form)


def assemble_matrix(form: fem.Form, bcs: Sequence[fem.DirichletBC] = (),
                    diagonal: float = 1.0) -> PETSc.Mat:
    """The assembled (not yet ``assemble()``-finalised) matrix of the bilinear ``form``, with
    ``diagonal`` on the rows and columns of Dirichlet dofs (``diagonal=`` became ``diag=``)."""
    if NEW_API:
        return fem_petsc.assemble_matrix(form, bcs=list(bcs), diag=diagonal)
    return fem_petsc.assemble_matrix(form, bcs=list(bcs), diagonal=diagonal)


def interpolation_points(space: fem.FunctionSpace) -> np.ndarray:
    """The reference points at which ``space``'s element interpolates (for
    ``fem.Expression``; a method in 0.9, a property since 0.10)."""
    points = space.element.interpolation_points
    return points if NEW_API else points()


def with_quadrature_degree(form: ufl.Form, degree: int) -> ufl.Form:
    """``form`` with ``quadrature_degree = degree`` on every integral that has no degree.

    FFCx takes the degree from each integral's metadata and ignores
    ``form_compiler_options["quadrature_degree"]``; without it UFL's estimate inflates to
    about 14 for the shell energies (sqrt, atan2), 53 points per triangle.
    """
    integrals = form.integrals()
    if all("quadrature_degree" in integral.metadata() for integral in integrals):
        return form  # a new Form would only walk every integrand again (UFL's constants)
    return ufl.Form([
        integral if "quadrature_degree" in integral.metadata()
        else integral.reconstruct(metadata={**integral.metadata(), "quadrature_degree": degree})
        for integral in integrals
    ])


def quadrature_metadata(degree: int) -> dict[str, int]:
    """Measure metadata fixing the quadrature degree (see :func:`with_quadrature_degree`)."""
    return {"quadrature_degree": int(degree)}


def constant(domain, value) -> fem.Constant:
    """``fem.Constant(domain, value)`` whose place among the operands of UFL sums and products
    does not depend on how many constants the process created before (module docstring)."""
    c = fem.Constant(domain, PETSc.ScalarType(value) if np.isscalar(value) else value)
    c._repr = f"Constant({c.ufl_domain()!r}, {c.ufl_shape!r}, {c.count():012d})"
    return c


def toolchain_versions() -> dict[str, str]:
    """The versions of the toolchain a result was computed with: dolfinx, basix, UFL, FFCx,
    PETSc and SLEPc (the libraries' versions, not only their bindings')."""
    import basix
    import ffcx
    from slepc4py import SLEPc

    def dotted(version) -> str:
        return ".".join(str(v) for v in version)

    return {"dolfinx": dolfinx.__version__, "basix": basix.__version__,
            "ufl": ufl.__version__, "ffcx": ffcx.__version__,
            "petsc": dotted(PETSc.Sys.getVersion()), "slepc": dotted(SLEPc.Sys.getVersion())}
