"""``[output] formats``: fields that meshio (hence ParaView, VisIt) reads, checked against the
run's own recorded values and, for the meridian in its real geometry, against the closed-form
meridian of the spherical cap."""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest
from conftest import SCENES, fenics_kl

from fenics_kl import api
from fenics_kl.cli import INCOMPLETE
from fenics_kl.output.formats import SEGMENTS
from fenics_kl.scene import SceneError, parse_scene


def scene_data(name: str, **tables) -> dict:
    data = tomllib.loads((SCENES / f"{name}.toml").read_text())
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return data


def xdmf_times(path: Path) -> list[float]:
    """The Time values of an XDMF temporal collection, in file order."""
    return [float(t.get("Value")) for t in ET.parse(path).getroot().iter("Time")]


def last_data(path: Path, cells: bool = False):
    """Points, the last state's ``displacement`` and its time (and the cells), through
    meshio's XDMF time-series reader."""
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        points, blocks = reader.read_points_cells()
        for k in range(reader.num_steps):
            t, point_data, _ = reader.read_data(k)
    if cells:
        return points, point_data["displacement"], t, {b.type: b.data for b in blocks}
    return points, point_data["displacement"], t


@pytest.fixture(scope="module")
def cap_run(tmp_path_factory):
    """cap-lambda5, three path steps, no frequencies: meridian.xdmf and revolved.xdmf."""
    out = tmp_path_factory.mktemp("cap")
    data = scene_data("cap-lambda5", path={"max_steps": 3}, stability={"frequencies": 0},
                      output={"plots": False, "formats": ["xdmf", "revolved"]})
    seen = []  # states readable in meridian.xdmf while the run goes on (a killed run's)

    def on_point(point: api.Point) -> None:
        points, u, t = last_data(out / "meridian.xdmf")
        seen.append((len(xdmf_times(out / "meridian.xdmf")), t, u[np.argmin(points[:, 0]), 1]))
        assert t == point.load and -u[np.argmin(points[:, 0]), 1] == pytest.approx(
            point.values["w_apex"], abs=1e-10)

    result = api.run(data, out, on_point=on_point)
    assert [n for n, _, _ in seen] == list(range(1, len(result.path["load"]) + 1))
    return result, data


def cap_meridian(data: dict, r: np.ndarray) -> np.ndarray:
    """z(r) of the scene's spherical cap: r = R sin(phi), z = R cos(phi) - R cos(alpha)
    (edge at z = 0, apex at the rise), alpha = asin(a / R)."""
    R, a = data["geometry"]["R"], data["geometry"]["a"]
    alpha = math.asin(a / R)
    phi = np.arcsin(np.clip(r / R, 0.0, 1.0))
    return R * np.cos(phi) - R * math.cos(alpha)


def test_meridian_xdmf_is_the_meridian_in_r_z_with_the_final_displacement(cap_run):
    result, data = cap_run
    path = result.out / "meridian.xdmf"
    points, u, t = last_data(path)
    assert points.shape[1] == 2
    # every node on the closed-form meridian r = R sin(phi), z = R cos(phi) - R cos(alpha)
    R = data["geometry"]["R"]
    assert np.allclose(points[:, 1], cap_meridian(data, points[:, 0]), rtol=0, atol=1e-12 * R)
    assert points[:, 0].min() == pytest.approx(0.0, abs=1e-14)
    assert points[:, 0].max() == pytest.approx(data["geometry"]["a"], rel=1e-12)
    # times: the recorded loads; the apex displacement: the probe w_apex = -u_z(0)
    assert xdmf_times(path) == pytest.approx(list(result.path["load"]), rel=1e-14)
    assert t == pytest.approx(result.path["load"][-1], rel=1e-14)
    assert result.path["w_apex"][-1] > 1e-4 * data["geometry"]["a"]  # a real deflection
    apex = np.argmin(points[:, 0])
    assert -u[apex, 1] == pytest.approx(result.path["w_apex"][-1], abs=1e-10)
    assert u[apex, 0] == pytest.approx(0.0, abs=1e-12)  # the axis stays on the axis


def test_revolved_xdmf_is_a_surface_of_revolution_with_the_rotated_displacement(cap_run):
    result, data = cap_run
    points, u, _, cells = last_data(result.out / "revolved.xdmf", cells=True)
    planar, u_rz, _ = last_data(result.out / "meridian.xdmf")
    n = len(planar)
    assert points.shape == (SEGMENTS * n, 3)
    theta = np.repeat(np.arange(SEGMENTS) * 2 * np.pi / SEGMENTS, n)
    r = np.hypot(points[:, 0], points[:, 1])
    assert np.allclose(r, np.tile(planar[:, 0], SEGMENTS), rtol=0, atol=1e-14)
    assert np.allclose(points[:, 2], cap_meridian(data, r), rtol=0, atol=1e-12)
    # the displacement (u_r e_r(theta) + u_z e_z): radial part along e_r, hoop part zero
    ur, uz = np.tile(u_rz[:, 0], SEGMENTS), np.tile(u_rz[:, 1], SEGMENTS)
    assert np.allclose(u[:, 0], ur * np.cos(theta), rtol=0, atol=1e-15)
    assert np.allclose(u[:, 1], ur * np.sin(theta), rtol=0, atol=1e-15)
    assert np.array_equal(u[:, 2], uz)
    assert cells["quad"].shape == (SEGMENTS * (n - 1), 4)


def test_surface_xdmf_and_vtu_hold_the_displacement_at_the_recorded_loads(tmp_path):
    loads = [45.0, 90.0]
    data = scene_data("scordelis-lo", mesh={"elements": 4},
                      solver={"load_steps": loads},
                      output={"fields": True, "formats": ["xdmf", "vtu"]})
    result = api.run(data, tmp_path)
    assert result.converged
    path = tmp_path / "fields.xdmf"
    assert xdmf_times(path) == pytest.approx(list(result.path["load"]), rel=1e-14)
    assert list(result.path["load"]) == pytest.approx(loads, rel=1e-14)
    points, u, t = last_data(path)
    assert t == pytest.approx(loads[-1], rel=1e-14)
    # the probe point (a mesh vertex: the free edge's end on the symmetry plane)
    assert result.path["uz_free_edge_mid"][-1] > 0.1  # a real deflection (reference 0.3006)
    probe = np.asarray(data["probes"]["uz_free_edge_mid"]["point"])
    k = np.argmin(np.linalg.norm(points - probe, axis=1))
    assert np.linalg.norm(points[k] - probe) < 1e-9 * data["geometry"]["R"]
    assert -u[k, 2] == pytest.approx(result.path["uz_free_edge_mid"][-1], abs=1e-10)
    # the VTU of each state: VTK 2.2 Lagrange cells, which ParaView reads and meshio 5.3 does
    # not, so its ascii arrays are read here as XML
    pvd = ET.parse(tmp_path / "fields.pvd").getroot()
    datasets = list(pvd.iter("DataSet"))
    assert [float(d.get("timestep")) for d in datasets] == pytest.approx(loads, rel=1e-14)
    pieces = ET.parse(tmp_path / datasets[-1].get("file")).getroot().iter("Piece")
    vtu = ET.parse(tmp_path / next(pieces).get("Source")).getroot()  # one rank: one piece
    arrays = {a.get("Name"): np.array(a.text.split(), dtype=float)
              for a in vtu.iter("DataArray")}
    nodes = arrays[None].reshape(-1, 3)  # the Points array has no name
    u_p = arrays["displacement"].reshape(-1, 3)
    # P2 (the scene's degree): vertices and edge midpoints, 69 = VTK_LAGRANGE_TRIANGLE
    assert set(arrays["types"]) == {69.0}
    assert len(nodes) > len(points)
    k = np.argmin(np.linalg.norm(nodes - probe, axis=1))
    assert np.linalg.norm(nodes[k] - probe) < 1e-9 * data["geometry"]["R"]
    assert -u_p[k, 2] == pytest.approx(result.path["uz_free_edge_mid"][-1], abs=1e-10)


@pytest.mark.mpi
def test_meridian_files_are_the_same_on_two_ranks(cap_run, tmp_path):
    """The nodes gathered on rank 0 (shared ones once): the same points, times and
    displacement (to solver tolerance) as the serial run."""
    serial, _ = cap_run
    values = ["path.max_steps=3", "stability.frequencies=0", "output.plots=false",
              'output.formats=["xdmf", "revolved"]']
    result = fenics_kl("run", str(SCENES / "cap-lambda5.toml"), "--out", str(tmp_path / "p"),
                       "-q", *(a for v in values for a in ("--set", v)), ranks=2, check=False)
    assert result.returncode == INCOMPLETE, result.stderr  # max_steps before the stop probe
    for name in ("meridian.xdmf", "revolved.xdmf"):
        points, u, _ = last_data(serial.out / name)
        points2, u2, _ = last_data(tmp_path / "p" / name)
        assert np.array_equal(points2, points)
        assert xdmf_times(tmp_path / "p" / name) == pytest.approx(xdmf_times(serial.out / name),
                                                                  rel=1e-8)
        assert np.allclose(u2, u, rtol=0, atol=1e-8 * np.abs(u).max())


@pytest.mark.parametrize(("name", "formats", "message"), [
    ("cap-lambda5", ["xdmf", "gif"], "'gif' is not allowed"),
    ("cap-lambda5", ["vtu"], "'vtu' needs model = 'surface'"),
    ("scordelis-lo", ["revolved"], "'revolved' needs model = 'axisymmetric'"),
])
def test_bad_formats_are_refused_naming_the_key(name, formats, message):
    with pytest.raises(SceneError, match=r"output\.formats") as error:
        parse_scene(scene_data(name, output={"formats": formats}), f"{name}.toml")
    assert message in str(error.value)
