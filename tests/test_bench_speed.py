"""The side-by-side benchmark's parsing and arithmetic (``scripts/bench.py --only speed``,
issue 14), on canned peer output: no peer code, no toolchain run.

A peer prints its banner and progress, then its record as the last stdout line
(``scripts/peers/common.py``). The record's ``best`` must be the fastest run within the
tolerance (not the most accurate), the ratios fenics-kl's time over that run's, and a
target is met only when fenics-kl is within the tolerance and the ratio within the bound.
The expected values below are worked out by hand from the canned numbers.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from accuracy_vs_cost import PROBLEMS, speed_lines  # noqa: E402
from bench import (  # noqa: E402
    coarse_to_fine,
    fastest_round,
    peer_record,
    peer_seconds,
    solve_seconds,
    speed_ratios,
    speed_target,
)
from peers.common import fastest_within, reference  # noqa: E402

#: three runs of a peer: too coarse (fast), within (slow), within (faster than the last)
RUNS = [
    {"label": "T3, 4x4 quarter", "dofs": 106, "value": 2210.56, "error": 7.07e-3,
     "seconds": 0.43, "steps": 22, "iterations": 90},
    {"label": "Q4, 16x16 quarter", "dofs": 1582, "value": 2226.70, "error": 1.8e-4,
     "seconds": 6.75, "steps": 22, "iterations": 88},
    {"label": "T3, 8x8 quarter", "dofs": 406, "value": 2224.70, "error": 7.2e-4,
     "seconds": 1.25, "steps": 22, "iterations": 88},
]


def canned_stdout(best: dict | None, ref: float = 2226.3) -> str:
    record = {"peer": "kratos", "version": "10.4.4", "problem": "hinged-roof",
              "quantity": "first limit load [N]", "reference": ref, "tolerance": 1e-3,
              "runs": RUNS, "best": best}
    banner = " |  /           |\n Multi-Physics 10.4\nImporting    KratosStructuralMechanics\n"
    return banner + json.dumps(record) + "\n\n"


def test_best_is_the_fastest_run_within_the_tolerance():
    assert fastest_within(RUNS, 1e-3)["label"] == "T3, 8x8 quarter"  # 1.25 s < 6.75 s
    assert fastest_within(RUNS, 1e-4) is None  # none is within 0.01 %
    assert fastest_within(RUNS, 1e-2)["label"] == "T3, 4x4 quarter"


def test_peer_record_is_the_last_json_line_after_the_banner():
    record = peer_record(canned_stdout(RUNS[2]))
    assert record["peer"] == "kratos"
    assert record["best"]["seconds"] == 1.25
    assert len(record["runs"]) == 3


def test_peer_record_refuses_incomplete_or_inconsistent_records():
    with pytest.raises(ValueError, match="best run"):
        peer_record(canned_stdout(RUNS[0]))  # 0.7 % is not within 0.1 %
    with pytest.raises(ValueError, match="without runs"):
        peer_record('{"peer": "x", "version": "1", "problem": "p", "reference": 1, '
                    '"tolerance": 0.001, "best": null}')
    with pytest.raises(ValueError, match="not a JSON object"):
        peer_record("banner only\n")
    with pytest.raises(ValueError, match="no line"):
        peer_record("\n\n")


def test_ratios_are_fenics_kl_time_over_the_peer_best():
    peers = {"kratos": peer_record(canned_stdout(RUNS[2]))}
    timed = {"solve_s": 2.5, "process_s": 5.0, "reference": 2226.3, "error": 1.5e-4}
    ratios = speed_ratios(timed, peers)["kratos"]
    assert ratios["peer_run"] == "T3, 8x8 quarter"
    assert ratios["solve_ratio"] == pytest.approx(2.0)  # 2.5 s / 1.25 s
    assert ratios["process_ratio"] == pytest.approx(4.0)  # 5.0 s / 1.25 s
    assert ratios["fenics_kl_within"]
    entry = {"fenics_kl": {"timed": timed}, "ratios": {"kratos": ratios}}
    assert speed_target("hinged-roof", entry)["met"]  # 2.0 <= 2 x Kratos
    ratios["solve_ratio"] = 2.01
    assert not speed_target("hinged-roof", entry)["met"]


def test_a_peer_without_a_run_within_the_tolerance_has_no_ratio():
    peers = {"kratos": peer_record(canned_stdout(None))}
    timed = {"solve_s": 2.5, "process_s": 5.0, "reference": 2226.3, "error": 1.5e-4}
    ratios = speed_ratios(timed, peers)["kratos"]
    assert ratios["solve_ratio"] is None
    entry = {"fenics_kl": {"timed": timed}, "ratios": {"kratos": ratios}}
    assert not speed_target("hinged-roof", entry)["met"]


def test_ratios_refuse_different_references():
    peers = {"kratos": peer_record(canned_stdout(RUNS[2], ref=2226.0))}
    with pytest.raises(ValueError, match="against"):
        speed_ratios({"solve_s": 1.0, "process_s": 1.0, "reference": 2226.3, "error": 0.0}, peers)


def test_fenics_kl_outside_the_tolerance_misses_the_target_at_any_speed():
    peers = {"kratos": peer_record(canned_stdout(RUNS[2]))}
    timed = {"solve_s": 0.1, "process_s": 0.2, "reference": 2226.3, "error": 3.6e-3}
    entry = {"fenics_kl": {"timed": timed}, "ratios": speed_ratios(timed, peers)}
    assert not speed_target("hinged-roof", entry)["met"]


def test_the_cap_target_needs_time_wave_number_and_load():
    def entry(seconds, n, error):
        return {"fenics_kl": {"timed": {"solve_s": seconds, "n": n}}, "check": {"n": 9},
                "error": error}

    assert speed_target("cap-3d-lambda8", entry(59.0, 9, 0.009))["met"]
    assert not speed_target("cap-3d-lambda8", entry(61.0, 9, 0.009))["met"]
    assert not speed_target("cap-3d-lambda8", entry(59.0, 8, 0.009))["met"]
    assert not speed_target("cap-3d-lambda8", entry(59.0, 9, 0.011))["met"]


def test_the_roof_reference_is_the_published_limit_in_newtons():
    """0.7421 x the scene's 3000 N force (Sze, Liu & Lo 2004), stated once in PROBLEMS."""
    value, _, quantity = reference("hinged-roof")
    assert value == pytest.approx(0.7421 * 3000.0)
    assert PROBLEMS["hinged-roof"].changes["path"]["stop_at_limit"]
    assert "N" in quantity


def test_the_document_table_shows_the_computed_ratio():
    record = peer_record(canned_stdout(RUNS[2]))
    timed = {"solve_s": 2.5, "process_s": 5.0, "reference": 2226.3, "error": 1.5e-4,
             "value": 2225.97, "dofs": 1875, "steps": 41, "newton_iterations": 82}
    first = {"process_s": 40.0, "jit_time_s": 30.0}
    entry = {"fenics_kl": {"first": first, "timed": timed}, "peers": {"kratos": record},
             "ratios": speed_ratios(timed, {"kratos": {**record, "process_s": 3.0}}),
             "load_average_before": [1.0, 1.0, 1.0], "load_average_after": [2.0, 1.5, 1.0]}
    entry["peers"]["kratos"]["process_s"] = 3.0
    entry["target"] = speed_target("hinged-roof", entry)
    text = "\n".join(speed_lines({"machine": {"cores": 2}, "cases": {"hinged-roof": entry}}))
    assert "kratos: 2 (4 by process)" in text
    assert "| hinged-roof | within the tolerance in <= 2 x kratos's time | yes |" in text


def test_meshes_are_tried_coarse_to_fine_until_one_is_within_the_tolerance():
    errors = {4: 2.5e-3, 6: 3.7e-4, 8: 7e-5}
    tried = coarse_to_fine(lambda n: {"elements": n, "error": errors[n]}, (4, 6, 8), 1e-3)
    assert [t["elements"] for t in tried] == [4, 6]
    none_within = coarse_to_fine(lambda n: {"elements": n, "error": 1.0}, (4, 6), 1e-3)
    assert [t["elements"] for t in none_within] == [4, 6]  # the finest is reported, outside
    assert coarse_to_fine(lambda n: {"error": None}, (None,), 1e-3) == [{"error": None}]


def test_each_code_keeps_its_fastest_round():
    runs = [{"solve_s": 0.094, "round": 1}, {"solve_s": 0.051, "round": 2}]
    assert fastest_round(runs, solve_seconds)["round"] == 2
    peers = [{"best": {"seconds": 0.034}, "round": 1}, {"best": {"seconds": 0.049}, "round": 2},
             {"best": None, "round": 3}]
    assert fastest_round(peers, peer_seconds)["round"] == 1  # a round with no run within comes last
    assert fastest_round([{"best": None, "round": 1}], peer_seconds)["round"] == 1


def test_the_document_names_the_mesh_and_whether_it_is_the_shipped_one():
    import tomllib

    shipped = tomllib.loads((ROOT / "scenes" / "scordelis-lo.toml").read_text())["mesh"]
    for elements, mark in ((shipped["elements"], " (as shipped)"), (shipped["elements"] - 2, "")):
        timed = {"solve_s": 0.05, "process_s": 1.0, "reference": 0.3006, "error": 3.7e-4,
                 "value": 0.3005, "dofs": 741, "steps": 1, "newton_iterations": 1,
                 "degree": shipped["degree"], "elements": elements}
        entry = {"fenics_kl": {"first": {"process_s": 1.0, "jit_time_s": 0.05}, "timed": timed},
                 "peers": {}, "ratios": {}, "load_average_before": [1.0] * 3,
                 "load_average_after": [1.0] * 3,
                 "target": {"target": "t", "met": False}}
        text = "\n".join(speed_lines({"machine": {"cores": 2}, "cases": {"scordelis-lo": entry}}))
        assert (f"| scordelis-lo | fenics-kl | p = {shipped['degree']}, {elements} elements{mark} |"
                in text)
