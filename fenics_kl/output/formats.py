"""Fields in formats every viewer opens (meshio, ParaView, VisIt), besides the VTX of
:mod:`fenics_kl.output.fields`; the time of a state is its load.

* surface model, ``xdmf``: ``DIR/fields.xdmf`` (+ ``.h5``), the displacement interpolated
  into P1 on the (affine) surface mesh, the degree XDMF stores with the mesh; the nodal
  values are exact, only the curve between the nodes is lost. ``vtu``: ``DIR/fields.pvd``
  with one ``.vtu`` per state through :class:`dolfinx.io.VTKFile`, which keeps the
  displacement's Lagrange degree (arbitrary-order Lagrange cells).
* meridian model, ``xdmf``: ``DIR/meridian.xdmf``, the meridian in its real geometry: the
  mesh coordinate of the meridian model is the parameter ``xi`` in [0, 1], so the points
  written are the reference positions ``(R, Z)`` of the Lagrange nodes (cells of the
  displacement's degree split into ``p`` segments) and the point data ``displacement`` is
  ``(u_r, u_z)`` there. ``revolved``: ``DIR/revolved.xdmf``, the same nodes swept about the
  axis into :data:`SEGMENTS` quadrilateral rows, displacement ``(u_r cos t, u_r sin t, u_z)``
  (torsionless axisymmetric deformation, seed 10.3). Written with ``meshio`` on one rank,
  data in ``.h5`` files beside them, both complete after every state (gathered on rank 0).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from dolfinx import fem, io

#: segments of the revolved meridian (a picture: 10 degrees each)
SEGMENTS = 36
#: the formats a scene may ask for in ``[output] formats``
FORMATS = ("vtx", "xdmf", "vtu", "revolved")


class SurfaceXdmfWriter:
    """``DIR/fields.xdmf``: the displacement in P1 at every recorded load."""

    def __init__(self, comm, out: Path, model, suffix: str = "", u=None):
        self.u = model.u if u is None else u
        msh = self.u.function_space.mesh
        self.p1 = fem.Function(fem.functionspace(msh, ("Lagrange", 1, (msh.geometry.dim,))),
                               name="displacement")
        self.file = io.XDMFFile(comm, str(Path(out) / f"fields{suffix}.xdmf"), "w")
        self.file.write_mesh(msh)

    def write(self, load: float) -> None:
        self.p1.interpolate(self.u)
        self.file.write_function(self.p1, float(load))

    def close(self) -> None:
        self.file.close()


class SurfaceVtuWriter:
    """``DIR/fields.pvd``: the displacement in its own Lagrange degree at every load."""

    def __init__(self, comm, out: Path, model, suffix: str = "", u=None):
        self.u = model.u if u is None else u
        self.u.name = "displacement"
        self.file = io.VTKFile(comm, str(Path(out) / f"fields{suffix}.pvd"), "w")

    def write(self, load: float) -> None:
        self.file.write_function(self.u, float(load))

    def close(self) -> None:
        self.file.close()


def meridian_nodes(model, u=None) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The Lagrange nodes of the meridian model in meridian order, gathered on rank 0 (None
    elsewhere): ``xi``, the reference ``(R, Z)`` and the displacement ``(u_r, u_z)`` of ``u``
    (a Function of the model's space; default the model's own)."""
    u = model.u if u is None else u
    V = u.function_space
    local = (V.tabulate_dof_coordinates()[:, 0], model.disc.X.x.array.reshape(-1, 2),
             u.x.array.reshape(-1, 2))
    gathered = V.mesh.comm.gather(local, root=0)
    if gathered is None:
        return None
    xi, X, u = (np.concatenate([g[k] for g in gathered]) for k in range(3))
    _, first = np.unique(xi, return_index=True)  # sorted; a node shared by ranks once
    return xi[first], X[first], u[first]


class MeridianXdmfWriter:
    """``DIR/meridian.xdmf`` (and ``revolved``: ``DIR/revolved.xdmf``) with meshio on rank 0."""

    def __init__(self, comm, out: Path, model, meridian: bool = True, revolved: bool = False,
                 suffix: str = "", u=None):
        import meshio

        self.model = model
        self.u = model.u if u is None else u
        self.writers = []
        nodes = meridian_nodes(model, self.u)
        if nodes is None:  # not rank 0
            return
        _, X, _ = nodes
        n = len(X)
        if meridian:
            cells = [("line", np.column_stack([np.arange(n - 1), np.arange(1, n)]))]
            self.writers.append((self._open(meshio, out / f"meridian{suffix}.xdmf", X, cells),
                                 self._planar))
        if revolved:
            t = np.linspace(0.0, 2 * np.pi, SEGMENTS, endpoint=False)
            self.cos, self.sin = np.cos(t), np.sin(t)
            points = np.column_stack([np.outer(self.cos, X[:, 0]).ravel(),
                                      np.outer(self.sin, X[:, 0]).ravel(),
                                      np.tile(X[:, 1], SEGMENTS)])
            k = np.arange(SEGMENTS)[:, None] * n
            k1 = np.roll(np.arange(SEGMENTS), -1)[:, None] * n
            j = np.arange(n - 1)[None, :]
            quads = np.stack([k + j, k + j + 1, k1 + j + 1, k1 + j], axis=-1).reshape(-1, 4)
            self.writers.append((self._open(meshio, out / f"revolved{suffix}.xdmf", points,
                                            [("quad", quads)]), self._swept))

    @staticmethod
    def _open(meshio, path: Path, points, cells):
        import h5py

        # meshio's own __enter__ would put the HDF5 file in the working directory (by the
        # file's stem): open it next to the XDMF file, the name its references carry
        writer = meshio.xdmf.TimeSeriesWriter(str(path))
        writer.h5_filename = str(path.with_suffix(".h5"))
        writer.h5_file = h5py.File(writer.h5_filename, "w")
        writer.write_points_cells(points, cells)
        return writer

    @staticmethod
    def _save(writer) -> None:
        """The XML (a few lines per state) rewritten, the HDF5 data flushed: complete files."""
        writer.h5_file.flush()
        ET.ElementTree(writer.xdmf_file).write(writer.filename, xml_declaration=True)

    @staticmethod
    def _planar(u: np.ndarray) -> np.ndarray:
        return u

    def _swept(self, u: np.ndarray) -> np.ndarray:
        return np.column_stack([np.outer(self.cos, u[:, 0]).ravel(),
                                np.outer(self.sin, u[:, 0]).ravel(),
                                np.tile(u[:, 1], SEGMENTS)])

    def write(self, load: float) -> None:
        nodes = meridian_nodes(self.model, self.u)
        if nodes is None:
            return
        u = nodes[2]
        for writer, values in self.writers:
            writer.write_data(float(load), point_data={"displacement": values(u)})
            self._save(writer)

    def close(self) -> None:
        for writer, _ in self.writers:
            writer.__exit__(None, None, None)  # the XML written, the HDF5 file closed
        self.writers = []


def format_writers(comm, out: Path, model, formats: list[str], suffix: str = "",
                   u=None) -> list:
    """The writers of ``formats`` (besides ``vtx``) for this model (``suffix``: a resumed
    run's own files, as the VTX ones); they write the displacement ``u`` holds (a Function
    of the model's space, default the model's own) when called."""
    out = Path(out)
    writers = []
    if model.disc.mesh.topology.dim == 1:
        if "xdmf" in formats or "revolved" in formats:
            writers.append(MeridianXdmfWriter(comm, out, model, meridian="xdmf" in formats,
                                              revolved="revolved" in formats, suffix=suffix,
                                              u=u))
        return writers
    if "xdmf" in formats:
        writers.append(SurfaceXdmfWriter(comm, out, model, suffix, u))
    if "vtu" in formats:
        writers.append(SurfaceVtuWriter(comm, out, model, suffix, u))
    return writers
