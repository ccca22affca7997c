"""Scene -> model: dispatch on ``[scene] model``."""

from __future__ import annotations

from mpi4py import MPI

from fenics_kl.models.problem import ShellModel


def build_model(scene, comm: MPI.Comm = MPI.COMM_WORLD) -> ShellModel:
    if scene.model == "axisymmetric":
        from fenics_kl.models import axisymmetric

        return axisymmetric.build_model(scene, comm)
    from fenics_kl.models import surface

    return surface.build_model(scene, comm)


def analysis_error(scene, model: ShellModel):
    """Why the built ``model`` cannot serve ``scene``'s analysis (a one-line SceneError to
    raise; None when it can): a surface model left free to move as a rigid body in a static,
    path or buckling analysis (its tangent is singular)."""
    if scene.model != "surface":
        return None
    from fenics_kl.models.surface import rigid_motion_error

    return rigid_motion_error(scene, model)
