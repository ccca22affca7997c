"""A point load acts at a mesh node: one placed off the shell, or on a node whose displacement
the boundary conditions fix (it would vanish), is refused with one line naming the entry.

The scenes are shipped ones with the load moved; the model is refused while it is built, so
nothing is compiled.
"""

from __future__ import annotations

import math
import re
import tomllib

import pytest
from conftest import SCENES, fenics_kl

ROOF = tomllib.loads((SCENES / "hinged-roof-6.35.toml").read_text())
R, ANGLE = ROOF["geometry"]["R"], math.radians(ROOF["geometry"]["angle"])


def _scene(tmp_path, position, force=None, name="hinged-roof-6.35"):
    """The scene with its first point load moved to ``position`` (and given ``force``)."""
    text = (SCENES / f"{name}.toml").read_text()
    entry = re.search(r"\{ position = \[[^]]*\], force = \[[^]]*\] \}", text).group(0)
    force = force or [float(v) for v in re.search(r"force = \[([^]]*)\]", entry).group(1)
                                                   .split(",")]
    moved = f"{{ position = {list(position)}, force = {list(force)} }}"
    path = tmp_path / f"{name}-moved.toml"
    path.write_text(text.replace(entry, moved, 1))
    return path


def _refused(tmp_path, scene, ranks: int = 1) -> str:
    result = fenics_kl("run", str(scene), "--out", str(tmp_path / "out"), ranks=ranks,
                       check=False)
    lines = result.stderr.strip().splitlines()
    if ranks > 1:  # mpirun adds lines of its own about the exit status
        lines = [line for line in lines if line.startswith("fenics-kl:")]
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    return lines[0]


@pytest.mark.parametrize("ranks", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_a_point_load_10_mm_off_the_shell_is_refused(tmp_path, ranks):
    # the crown (0, 0, R) is a mesh node of the roof; the load 10 mm above it (units: mm)
    line = _refused(tmp_path, _scene(tmp_path, [0.0, 0.0, R + 10.0]), ranks)
    assert "loads.point[0].position" in line and str(tmp_path) in line
    assert re.search(r"is 10 from the nearest mesh node \[0, 0, 2540\]", line)
    tolerance = float(re.search(r"within (\S+) of it", line).group(1))
    assert 0 < tolerance < 10


def test_a_point_load_on_a_fixed_node_is_refused(tmp_path):
    # a corner of the hinged (simply supported) straight edge x = 0, y = R sin(angle / 2)
    edge = [0.0, R * math.sin(ANGLE / 2), R * math.cos(ANGLE / 2)]
    line = _refused(tmp_path, _scene(tmp_path, edge))
    assert "loads.point[0].force" in line and "x, y, z displacement fixed" in line
    assert line.endswith("would vanish there")


def test_a_force_component_on_a_symmetry_plane_normal_is_refused(tmp_path):
    # hemisphere quarter: the load point (R, 0, -R) lies on the symmetry plane y = 0, where
    # u_y is fixed; a y component of the force there would be lost
    line = _refused(tmp_path, _scene(tmp_path, [10.0, 0.0, -10.0], [1.0, 0.5, 0.0],
                                     name="hemisphere-hole"))
    assert "loads.point[0].force" in line and "lose its y component" in line
