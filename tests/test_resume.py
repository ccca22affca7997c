"""Nothing lost: a path run killed midway keeps every completed step, and `--resume DIR`
continues from the last saved state to the same path as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, SCENES, fenics_kl, read_results


def test_killed_path_run_resumes_to_the_uninterrupted_path(tmp_path):
    scene = str(SCENES / "cap-lambda4.toml")
    reference = tmp_path / "uninterrupted"
    fenics_kl("run", scene, "--out", str(reference), "-q")
    summary, rows = read_results(reference)

    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-m", "fenics_kl", "run", scene, "--out", str(out), "-q"],
        env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT,
    )
    deadline = time.monotonic() + 300
    csv = out / "path.csv"
    while time.monotonic() < deadline and process.poll() is None:
        if csv.exists() and len(csv.read_text().splitlines()) > 40:  # past the first limit
            break
        time.sleep(0.05)
    assert process.poll() is None, "the run ended before it could be killed"
    process.send_signal(signal.SIGKILL)
    process.wait()
    _, partial = read_results(out)
    assert 0 < len(partial) < len(rows)
    for a, b in zip(partial, rows, strict=False):  # completed steps are kept, unchanged
        assert a == b

    fenics_kl("run", scene, "--resume", str(out), "-q")
    resumed_summary, resumed = read_results(out)
    assert resumed_summary["converged"] and resumed_summary["resumed_from_step"] > 0
    assert len(resumed) == len(rows)
    for a, b in zip(resumed, rows, strict=True):
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-8, abs=1e-12), key
    assert [p["load"] for p in resumed_summary["limit_points"]] == pytest.approx(
        [p["load"] for p in summary["limit_points"]], rel=1e-8)
    # the meridian samples behind the pictures: every state, as in the uninterrupted run
    from fenics_kl.output.meridian import read_meridian

    full, continued = (read_meridian(d / "meridian.csv") for d in (reference, out))
    assert set(continued) == set(full)
    for label in ("limit 1", "limit 2", f"step {len(rows) - 1}"):
        assert continued[label]["z"] == pytest.approx(full[label]["z"], rel=1e-8, abs=1e-12)


def test_resume_without_state_is_a_clear_error(tmp_path):
    result = fenics_kl("run", str(SCENES / "cap-lambda4.toml"), "--resume", str(tmp_path),
                       check=False)
    assert result.returncode == 1 and "no saved path state" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_checkpoints_at_the_start_at_critical_points_and_once_a_second():
    from mpi4py import MPI

    from fenics_kl import analyses

    interval = analyses.CHECKPOINT_SECONDS  # the advances below are fractions of it
    clock = [100.0]
    checkpoints = analyses.Checkpoints(MPI.COMM_WORLD, clock=lambda: clock[0])
    due = []
    for advance, critical in [(0, False), (0.3, False), (0.3, True), (0.5, False), (0.6, False),
                              (0.2, False)]:
        clock[0] += advance * interval
        due.append(checkpoints.due(critical))
    assert due == [True, False, True, False, True, False]
