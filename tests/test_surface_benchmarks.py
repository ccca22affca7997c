"""Issue 3's shell benchmarks on the surface model, run through the CLI from the scene files.

Each test runs ``scenes/<name>.toml`` and compares the probe written into ``summary.json``
with the *published* reference (cited per test); nothing asserted here was computed by this
code. The three linear benchmarks use Koiter's linear measures and share compiled forms where
their conditions allow: the pinched cylinder and the hemisphere have the same form (P3,
linear, symmetry planes x and y, point loads as vertex forces); the Scordelis–Lo roof is P2
with the self-weight. The cantilever is the nonlinear P2 form with a clamped edge and a line load.
"""

from __future__ import annotations

import pytest


def probe(run_scene, scene: str, name: str) -> float:
    summary, rows = run_scene(scene)
    assert summary["converged"], summary.get("error")
    assert rows, "no converged state in path.csv"
    return summary["probes"][name]


def test_scordelis_lo_roof(run_scene):
    """Scordelis–Lo roof: free-edge midpoint vertical displacement 0.3006 under self-weight 90.

    Reference: the converged thin-shell (Kirchhoff–Love) value 0.3006 quoted with the
    obstacle course of Belytschko et al., Comput. Methods Appl. Mech. Eng. 51 (1985) 221
    (MacNeal & Harder, Finite Elem. Anal. Des. 1 (1985) 3, give 0.3024 with shear).
    Quarter, P2, 16 x 16 structured (2,277 dofs); asserted to 1%.
    """
    assert probe(run_scene, "scordelis-lo", "uz_free_edge_mid") == pytest.approx(0.3006, rel=0.01)


def test_pinched_cylinder(run_scene):
    """Pinched cylinder with rigid diaphragms: radial displacement under a unit load 1.82488e-5.

    Reference: the series solution quoted by Belytschko et al. (1985) and MacNeal & Harder
    (1985), 1.82488e-5 (1.8248e-5). Quarter of the closed cylinder, P3, 16 elements along the
    half length (22,197 dofs); asserted to 2%.
    """
    summary, rows = run_scene("pinched-cylinder")
    assert summary["converged"], summary.get("error")
    assert summary["probes"]["ur_load_point"] == pytest.approx(1.82488e-5, rel=0.02)
    # the whole structure's load: the published unit load P (each modelled point load lies on
    # both symmetry planes and is P/4), in summary.json and path.csv
    assert summary["structure_load"] == pytest.approx(1.0, rel=1e-14)
    assert rows[-1]["structure_load"] == pytest.approx(1.0, rel=1e-14)
    assert summary["structure_fraction"] == 0.25


def test_hemisphere_with_hole(run_scene):
    """Pinched hemisphere, 18 degree hole: radial displacement at a load 0.0935 (loads of 2).

    Reference: 0.0935, the Kirchhoff–Love value quoted for this problem (MacNeal & Harder
    1985 give 0.094; Belytschko et al. 1985). Quarter, P3, 16 elements along the quarter
    meridian (7,176 dofs); asserted to 2%.
    """
    summary, rows = run_scene("hemisphere-hole")
    assert summary["converged"], summary.get("error")
    assert summary["probes"]["ur_load_point"] == pytest.approx(0.0935, rel=0.02)
    # the whole structure's load: the published 2 per point (each modelled point load lies on
    # one symmetry plane and is half of it), in summary.json and path.csv
    assert summary["structure_load"] == pytest.approx(2.0, rel=1e-14)
    assert rows[-1]["structure_load"] == pytest.approx(2.0, rel=1e-14)


def test_cantilever_end_shear_large_deflection(run_scene):
    """Cantilever strip under end shear 4: tip displacements -u = 3.286, w = 6.698 at P = 4.

    Reference: Sze, Liu & Lo, "Popular benchmark problems for geometric nonlinear analysis
    of shells", Finite Elem. Anal. Des. 40 (2004) 1551 (cantilever under end shear).
    P2, 32 x 3 structured (1,365 dofs), 8 load steps; both asserted to 2%.
    """
    summary, rows = run_scene("cantilever-shear")
    assert summary["converged"], summary.get("error")
    assert summary["load"] == pytest.approx(4.0)
    assert len(rows) == 8
    assert summary["probes"]["ux_tip"] == pytest.approx(3.286, rel=0.02)
    assert summary["probes"]["uz_tip"] == pytest.approx(6.698, rel=0.02)
