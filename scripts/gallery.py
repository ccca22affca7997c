"""Generate docs/gallery.md: each shipped scene, a picture, the reference it is checked against.

    scripts/debian-run python3 scripts/gallery.py [SCENE ...] [--results DIR]

Runs every scene of ``scenes/`` (or the given ones) as ``fenics-kl run`` does, with the
pictures on and the ParaView fields off (``[output]`` overridden), copies its main picture
to ``docs/gallery/NAME.png`` and writes ``docs/gallery.md`` with the scene's description, its
reference (``[scene] reference``), a table of the published or closed-form values next to the
computed ones, and the run's size and wall time. The computed numbers come from the run; the
closed forms are evaluated from the scene's own data; the published values are those the
scene's ``reference`` cites.
"""

from __future__ import annotations

import argparse
import copy
import math
import shutil
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: the main picture of a run, by preference
PICTURES = ("meridian-modes.png", "meridian-profiles.png", "deformed.png", "frequencies.png")
#: clamped circular plate: roots (k a) of J0 I1 + I0 J1 = 0 (Leissa; the paper's Table 3)
PLATE_ROOTS = (3.1962, 6.3064, 9.4395)
#: spherical caps, the paper's Table 4: (upper, lower) limit pressure / p_cl, f0 [Hz]
CAPS = {"cap-lambda3": (None, 1462.9), "cap-lambda4": ((0.5648, 0.4247), 1237.5),
        "cap-lambda5": ((0.6168, 0.2846), 1139.4)}
CAP_FREQUENCY = {"cap-modal-lambda3": 1462.9, "cap-modal-lambda4": 1237.5,
                 "cap-modal-lambda5": 1139.4}


def classical_pressure(data: dict) -> float:
    """Zoelly's ``p_cl`` of a cap scene's table (``harmonics.classical_pressure``)."""
    from fenics_kl.scene import parse_scene
    from fenics_kl.solvers.harmonics import classical_pressure as of_scene

    return of_scene(parse_scene(copy.deepcopy(data), data["scene"]["name"]))


def rigidity(data: dict) -> float:
    m = data["material"]
    return m["E"] * m["thickness"] ** 3 / (12 * (1 - m["nu"] ** 2))


def limits(summary: dict) -> list[float]:
    return [p["load"] for p in summary.get("limit_points", []) if p["kind"] == "limit"]


def first_bifurcation(data: dict, summary: dict) -> list[tuple[str, float | None, float | None]]:
    """A cap's first non-axisymmetric bifurcation (p / p_cl and n) against Huang (1964)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    from harmonic_table import HUANG

    published = HUANG.get(round(data["geometry"]["lambda"]), (None, None))
    found = min(summary.get("bifurcations", []), key=lambda b: b["load"], default=None)
    return [("first bifurcation p / p_cl (Huang 1964)", published[0],
             found["load_over_p_cl"] if found else None),
            ("its wave number n", published[1], found["n"] if found else None)]


def comparisons(name: str, data: dict, summary: dict, rows: list[dict]
                ) -> list[tuple[str, float | None, float | None]]:
    """``(quantity, reference, computed)`` rows for a scene (reference None: none known)."""
    probes = summary.get("probes", {})
    if name.startswith(("cap-harmonics-", "cap-3d-")):
        return first_bifurcation(data, summary)
    if name == "elastica-branch":
        m, L = data["material"], data["geometry"]["L"]
        width = data["geometry"]["b"]
        euler = math.pi**2 * m["E"] * m["thickness"] ** 3 / 12 * width / (4 * L**2)
        found = [p["load"] for p in summary.get("limit_points", [])
                 if p["kind"] == "bifurcation"]
        return [("bifurcation load P_cr = pi^2 E I / (4 L^2) [N]", euler,
                 found[0] if found else None)]
    if name in CAPS or name.startswith("cap-lambda"):
        p_cl = classical_pressure(data)
        found = [load / p_cl for load in limits(summary)]
        published, f0 = CAPS.get(name, (None, None))
        table = [(f"limit pressure {i + 1} / p_cl", published[i] if published else None, v)
                 for i, v in enumerate(found)]
        if name == "cap-lambda3" or (published and not found):
            table.append(("limit points", len(published or ()), len(found)))
        table.append(("f1 at zero load [Hz]", f0, rows[0].get("f1_hz") if rows else None))
        return table
    if name in CAP_FREQUENCY:
        return [("f1 [Hz]", CAP_FREQUENCY[name], summary["frequencies_hz"][0])]
    if name == "plate-vibration":
        m, a = data["material"], data["geometry"]["radius"]
        scale = math.sqrt(rigidity(data) / (m["rho"] * m["thickness"])) / (2 * math.pi * a**2)
        return [(f"f{i + 1} [Hz] = (ka)^2 / (2 pi a^2) sqrt(D / rho h)", root**2 * scale, f)
                for i, (root, f) in enumerate(zip(PLATE_ROOTS, summary["frequencies_hz"],
                                                  strict=False))]
    if name == "clamped-plate":
        first = rows[0]
        a = data["geometry"]["radius"]
        return [(f"w0 at {first['load']:g} Pa, q a^4 / (64 D)",
                 first["load"] * a**4 / (64 * rigidity(data)), first["w_center"])]
    if name == "cylinder-buckling":
        m, R = data["material"], data["geometry"]["R"]
        classical = m["E"] * m["thickness"] ** 2 / (R * math.sqrt(3 * (1 - m["nu"] ** 2)))
        return [("critical load [N/m], sigma_cl h = E h^2 / (R sqrt(3 (1 - nu^2)))", classical,
                 summary["buckling_factors"][0])]
    if name == "hinged-roof-12.7":
        found = limits(summary)
        return [("first limit load [N]", 0.7421 * 3000, found[0] if found else None),
                ("following minimum [N] (about)", 519.0, found[1] if len(found) > 1 else None)]
    if name == "hinged-roof-6.35":
        found = limits(summary)
        return [("first limit load [N]", 0.1953 * 3000, found[0] if found else None),
                ("lowest load [N]", -0.129 * 3000, min(r["load"] for r in rows))]
    if name == "strip-rollup":
        L = data["geometry"]["L"]
        return [("tip ux at M = 2 pi E I / L", -L, probes["ux_tip"]),
                ("tip uz at M = 2 pi E I / L", 0.0, probes["uz_tip"])]
    published = {
        "cantilever-shear": {"ux_tip": 3.286, "uz_tip": 6.698},
        "hemisphere-hole": {"ur_load_point": 0.0935},
        "pinched-cylinder": {"ur_load_point": 1.82488e-5},
        "scordelis-lo": {"uz_free_edge_mid": 0.3006},
        "slit-annular": {"uz_A": 13.891, "uz_B": 17.528},
    }.get(name, {})
    return [(probe, value, probes.get(probe)) for probe, value in published.items()]


def comparison_table(table) -> list[str]:
    if not table:
        return []
    lines = ["", "| quantity | reference | computed | relative difference |",
             "|---|---|---|---|"]
    for quantity, reference, computed in table:
        if reference is None or computed is None:
            difference = ""
        elif isinstance(reference, int):
            difference = "" if reference == computed else "differs"
        elif reference == 0:
            difference = f"{computed - reference:+.2e} (absolute)"
        else:
            difference = f"{computed / reference - 1:+.2e}"
        lines.append(f"| {quantity} | {_number(reference)} | {_number(computed)} | "
                     f"{difference} |")
    return lines


def _number(value) -> str:
    if value is None:
        return "(none)"
    return str(value) if isinstance(value, int) else f"{value:.6g}"


def run(path: Path, results: Path) -> tuple[dict, list[dict]] | None:
    """The scene computed into ``results/NAME`` with pictures on and fields off."""
    from fenics_kl.analyses import run_scene
    from fenics_kl.output.plots import replot  # noqa: F401  (matplotlib set up early)
    from fenics_kl.scene import parse_scene

    data = tomllib.loads(path.read_text())
    data["output"] = {**data.get("output", {}), "plots": True, "fields": False}
    out = results / path.stem
    if out.exists():
        shutil.rmtree(out)
    try:
        summary = run_scene(parse_scene(data, str(path)), out)
    except Exception as error:  # one failing scene must not stop the gallery
        print(f"{path.name}: failed: {error}", file=sys.stderr)
        return None
    rows = [{k: float(v) for k, v in row.items() if v not in ("", "nan")}
            for row in _read_csv(out / "path.csv")]
    return summary, rows


def _read_csv(path: Path) -> list[dict]:
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def pictures(out: Path, summary: dict) -> list[Path]:
    """The pictures of a run shown in the gallery: meridian modes or profiles (which show
    the path too); for a surface path the load-probe curve and the deformed surface; else
    the deformed surface, frequencies or the first load-probe curve."""
    curve = sorted(out.glob("load-*.png"))[:1]
    if summary["model"] == "surface" and summary["analysis"] == "path":
        return [path for path in [*curve, out / "deformed.png"] if path.exists()]
    return [path for path in [*(out / name for name in PICTURES), *curve] if path.exists()][:1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", type=Path)
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "gallery")
    args = parser.parse_args()
    scenes = args.scenes or sorted((ROOT / "scenes").glob("*.toml"))
    images = ROOT / "docs" / "gallery"
    images.mkdir(parents=True, exist_ok=True)
    lines = ["# Gallery", "", "Generated by `scripts/gallery.py`; every computed number below "
             "comes from the run shown (closed forms are evaluated from the scene's data, "
             "published values are those its reference cites).", ""]
    for scene in scenes:
        data = tomllib.loads(scene.read_text())
        head = data["scene"]
        start = time.perf_counter()
        result = run(scene, args.results)
        lines += [f"## {head['name']}", "", head.get("description", ""), ""]
        lines.append(f"- scene: `scenes/{scene.name}` ({head.get('model')}, "
                     f"{head.get('analysis')})")
        lines.append(f"- reference: {head.get('reference') or '(none stated)'}")
        if result is None:
            lines += ["- the run failed (see the script's output)", ""]
            continue
        summary, rows = result
        lines.append(f"- {summary['dofs']} dofs, {summary['steps']} steps, "
                     f"{summary['wall_time_s']:.1f} s wall ({summary['jit_time_s']:.1f} s JIT)")
        lines += comparison_table(comparisons(scene.stem, data, summary, rows))
        lines.append("")
        for i, image in enumerate(pictures(args.results / scene.stem, summary)):
            target = images / (f"{scene.stem}.png" if i == 0 else f"{scene.stem}-{i + 1}.png")
            shutil.copyfile(image, target)
            lines.append(f"![{head['name']}](gallery/{target.name})")
        lines.append("")
        print(f"{scene.name}: done in {time.perf_counter() - start:.1f} s", file=sys.stderr,
              flush=True)
    (ROOT / "docs" / "gallery.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
