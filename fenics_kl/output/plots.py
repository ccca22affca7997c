"""Pictures next to the results (matplotlib, written by rank 0 at the end of a run).

* ``load-PROBE.png``: the load against each probe, in the scene's units (``[scene] units``;
  a spherical cap under pressure also on a ``p / p_cl`` axis); stable segments of the path
  (no negative eigenvalue of the tangent) solid, unstable ones dashed; every located critical
  point marked and labelled (L1, B1, ... with its load in the legend; the harmonic check's
  first bifurcation with its wave number); the scene's ``[reference]`` values on the same
  axes (reference loads as dotted lines, reference probe values at their loads as crosses);
* ``frequencies.png``: the lowest frequencies along the path, signed (imaginary ones shown
  negative, as in the paper's Fig. 10), against the load and against the path step, the
  reference frequencies at the first state;
* ``harmonics.png`` (harmonic check): ``omega_n^2`` of each wave number ``n``, relative to its
  value at the first state, against the load; the first bifurcation and its reference marked;
* surface model: ``deformed.png``, the deformed surface at the last state coloured by the
  displacement's size (magnified when small), from ``deformed.npz`` (points, triangles,
  displacements; written at the end of a serial run; each curved P2+ triangle split in four
  through its edge nodes);
* axisymmetric model (from ``meridian.csv``, :mod:`fenics_kl.output.meridian`):
  ``meridian-profiles.png``, deformed meridians at chosen states lettered A, B, ... along the
  path and where they lie on it (the paper's Fig. 8), and ``meridian-resultants.png``, the
  meridional (solid) and hoop (dashed) resultants N and M along the meridian at the critical
  points and the last state (Fig. 9), and for modal and buckling analyses
  ``meridian-modes.png``, the modes on the reference meridian.

A run also writes ``scene.json`` (:func:`fenics_kl.output.results.save_scene`: the scene's
data), from which units and references are read again. All pictures can be drawn again from
a results folder: ``python3 -m fenics_kl.output.plots DIR [--profiles N]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from fenics_kl.output.results import read_scene

MARKERS = {"limit": ("o", "tab:red"), "bifurcation": ("s", "tab:purple")}
#: path.csv columns that are not probes
NOT_PROBES = ("step", "load", "structure_load", "negative_eigenvalues", "branch")
#: what the primary load is called on an axis, by its kind
LOAD_NAMES = {"pressure": "pressure p", "point": "force P", "line": "line load q",
              "self_weight": "self-weight g", "moment": "edge moment M"}
#: SI units shown with a prefix chosen for the values (name -> prefixes allowed)
PREFIXED = {"Pa": ("", "k", "M", "G"), "N": ("", "k", "M"), "N/m": ("", "k", "M"),
            "m": ("m", "")}
PREFIX = {"m": 1e-3, "": 1.0, "k": 1e3, "M": 1e6, "G": 1e9}
FONT = 10  # pictures are shown at about their pixel size: 10 pt at 100 dpi

plt.rcParams.update({"font.size": FONT, "legend.fontsize": FONT - 1,
                     "axes.titlesize": FONT + 1})


# -- the scene: units, normalisation, references ---------------------------------------------

@dataclass(frozen=True)
class Units:
    """Unit names of a scene's numbers (None: consistent units, not named)."""

    length: str | None = "m"
    force: str | None = "N"

    @classmethod
    def of(cls, scene) -> Units:
        """The units ``[scene] units`` states (default SI: m, N)."""
        text = (scene.raw.get("scene", {}).get("units") if scene is not None else None) or "m N"
        if text == "consistent":
            return cls(None, None)
        length, force = text.split()
        return cls(length, force)

    def load(self, kind: str | None) -> str | None:
        """The unit of a primary load of this kind."""
        if self.force is None or kind is None:
            return None
        area = {("m", "N"): "Pa", ("mm", "N"): "MPa", ("m", "kN"): "kPa"}.get(
            (self.length, self.force), f"{self.force}/{self.length}²")
        return {"pressure": area, "self_weight": area, "point": self.force,
                "line": f"{self.force}/{self.length}",
                "moment": f"{self.force} {self.length}/{self.length}"}.get(kind)


def display_unit(unit: str | None, values) -> tuple[float, str | None]:
    """``(factor, unit)`` to show ``values`` (given in ``unit``) with: an SI prefix that
    keeps the largest value between 1 and 1000 (values divided by the factor)."""
    if unit not in PREFIXED:
        return 1.0, unit
    finite = np.abs(np.asarray([v for v in values if v is not None], dtype=float))
    finite = finite[np.isfinite(finite)]
    largest = finite.max() if finite.size else 0.0
    if largest == 0.0:
        return 1.0, unit
    allowed = PREFIXED[unit]
    chosen = allowed[0]
    for prefix in allowed:  # ascending: the largest prefix the values still reach
        if largest >= PREFIX[prefix] * 0.999:
            chosen = prefix
    return PREFIX[chosen], chosen + unit


def with_unit(name: str, unit: str | None) -> str:
    """``name [unit]`` (``name`` alone for consistent units: the title says so)."""
    return f"{name} [{unit}]" if unit else name


def _title(context: Context, text: str) -> str:
    """A title, saying when the scene's numbers are in consistent (unnamed) units."""
    if context.units.length is None:
        return text + (" (consistent units)" if context.missing is None else
                       " (units unknown)")
    return text


@dataclass
class Context:
    """What a picture says about its scene: units, load name, normalisation, references."""

    units: Units = field(default_factory=lambda: Units(None, None))
    load_kind: str | None = None
    #: the classical buckling pressure of a spherical cap under pressure (p / p_cl axis)
    p_cl: float | None = None
    #: each ``[reference.NAME]`` entry evaluated: dicts of name, read, index, probe,
    #: at_load, expected, source, rtol, atol
    references: list[dict] = field(default_factory=list)
    #: the scene's description
    description: str = ""
    #: why the scene's data is unknown (no scene.json, ...), or None
    missing: str | None = None
    #: the validated scene (None when unknown)
    scene: Any = None

    @classmethod
    def of(cls, scene) -> Context:
        """The context of a validated scene (None: units and references unknown)."""
        if scene is None:
            return cls(missing="the run left no scene.json: units and references unknown")
        from fenics_kl import references

        p_cl = None
        if scene.geometry.get("kind") == "spherical_cap" and scene.primary_load == "pressure":
            p_cl = references.classical_pressure(scene)
        entries = []
        for name, entry in scene.references.items():
            try:
                expected = references.expected(entry, scene)
            except (KeyError, ValueError, ArithmeticError):
                continue
            entries.append({"name": name, **entry, "expected": expected,
                            "source": references.source(entry)})
        return cls(Units.of(scene), scene.primary_load, p_cl, entries, scene.description,
                   scene=scene)

    def load_unit(self) -> str | None:
        return self.units.load(self.load_kind)

    def load_name(self) -> str:
        return LOAD_NAMES.get(self.load_kind, "load")

    def probe_unit(self) -> str | None:
        return self.units.length  # every probe component is a displacement


def context_of(directory: Path) -> Context:
    """The context of a results folder (from its ``scene.json``)."""
    from fenics_kl.scene import SceneError

    try:
        return Context.of(read_scene(directory))
    except SceneError as error:
        return Context(missing=f"scene.json does not validate: {error}")


# -- the path ------------------------------------------------------------------------------

def critical_tags(summary: dict) -> list[dict]:
    """The critical points of a summary as drawn: each a dict with ``tag`` (L1, L2 limit
    points, B1 ... bifurcations, H1 the harmonic check's first bifurcation), ``kind``,
    ``load``, ``probes``, ``step`` and, when known, ``n``."""
    points, counts = [], {"limit": 0, "bifurcation": 0}
    for point in summary.get("limit_points", []):
        kind = point["kind"] if point["kind"] in counts else "bifurcation"
        counts[kind] += 1
        points.append({**point, "tag": f"{kind[0].upper()}{counts[kind]}",
                       "n": point.get("wave_number")})
    if summary.get("model") == "axisymmetric":  # the harmonic check's first (lowest) one
        harmonic = sorted((b for b in summary.get("bifurcations", []) if (b.get("n") or 0) > 0),
                          key=lambda b: b["load"])
        if harmonic:
            points.append({**harmonic[0], "kind": "bifurcation (harmonic check)", "tag": "H1"})
    return points


#: how a path state is drawn: (label, line style, colour)
STATES = {"stable": ("stable", "-", "tab:blue"),
          "unstable": ("unstable (negative eigenvalues)", "--", "tab:orange"),
          "harmonic": ("unstable to n >= 1 (harmonic check)", "-.", "tab:red")}


def state_of(row: dict[str, float]) -> str:
    """``stable`` (no negative eigenvalue of the tangent and, with the harmonic check, no
    negative ``omega2_n``), ``unstable`` (negative eigenvalues) or ``harmonic`` (stable
    axisymmetrically, unstable to some wave number n >= 1)."""
    if row.get("negative_eigenvalues", 0) > 0:
        return "unstable"
    if any(v < 0 for k, v in row.items() if k.startswith("omega2_n") and k != "omega2_n0"):
        return "harmonic"
    return "stable"


def _segments(rows: list[dict], points: list[dict], probe: str, loads: list[float],
              factor: float):
    """The path as ``(x, y, state)`` runs (:func:`state_of` of a segment's end): each
    critical point inserted before the row that detected it."""
    known = "negative_eigenvalues" in rows[0] or any(c.startswith("omega2_n") for c in rows[0])
    by_step: dict[int, list[dict]] = {}
    for point in points:
        if point["kind"] != "bifurcation (harmonic check)" and probe in point.get("probes", {}):
            by_step.setdefault(int(point["step"]), []).append(point)
    xs, ys, stable = [], [], []
    for row, load in zip(rows, loads, strict=True):
        for point in sorted(by_step.get(int(row["step"]), []), key=lambda p: p["load"]):
            xs.append(point["probes"][probe])
            ys.append(point["load"] * factor)
            stable.append(stable[-1] if stable else "stable")
        xs.append(row.get(probe, math.nan))
        ys.append(load)
        stable.append(state_of(row) if known else "stable")
    runs: list[tuple[list, list, str]] = []
    if len(xs) == 1:
        return [(xs, ys, stable[0])], known
    for i in range(1, len(xs)):
        if runs and runs[-1][2] == stable[i]:
            runs[-1][0].append(xs[i])
            runs[-1][1].append(ys[i])
        else:
            runs.append(([xs[i - 1], xs[i]], [ys[i - 1], ys[i]], stable[i]))
    return runs, known


def plot_results(directory: Path, summary: dict, rows: list[dict], probes: list[str],
                 frequency_columns: list[str], scene=None,
                 context: Context | None = None) -> list[Path]:
    """Write the path pictures of one run; returns their paths."""
    written = []
    if not rows:
        return written
    context = context or Context.of(scene)
    # a symmetric part model: the whole structure's load (path.csv ``structure_load``)
    factor = summary.get("structure_load_factor", 1.0)
    whole = "structure_load" in rows[0]
    loads = [r["structure_load"] if whole else r["load"] for r in rows]
    points = critical_tags(summary)
    scale, unit = display_unit(context.load_unit(), loads)
    load_label = with_unit(("whole structure: " if whole else "") + context.load_name(), unit)
    for name in probes:
        written.append(_load_probe(directory, summary, context, rows, name, loads, factor,
                                   points, scale, load_label))
    if frequency_columns:
        written.append(_frequencies(directory, summary, context, rows, frequency_columns,
                                    loads, factor, points, scale, load_label))
    harmonic = sorted((c for c in rows[0] if c.startswith("omega2_n")),
                      key=lambda c: int(c.removeprefix("omega2_n")))
    if harmonic:
        written.append(_harmonics(directory, summary, context, rows, harmonic, loads, points,
                                  scale, load_label))
    return written


def _normalised_axis(ax, context: Context, scale: float) -> None:
    """A right-hand ``p / p_cl`` axis (spherical caps under pressure)."""
    if context.p_cl is None:
        return
    ratio = scale / context.p_cl
    p_cl_scale, p_cl_unit = display_unit(context.load_unit(), [context.p_cl])
    secondary = ax.secondary_yaxis("right", functions=(lambda y: y * ratio,
                                                       lambda r: r / ratio))
    secondary.set_ylabel(f"p / p_cl  (p_cl = {context.p_cl / p_cl_scale:.4g} {p_cl_unit})")


def _short(value: float, scale: float, unit: str | None) -> str:
    text = "0" if value == 0 else f"{value / scale:#.4g}".rstrip(".")
    return text + (f" {unit}" if unit else "")


def _load_probe(directory, summary, context, rows, name, loads, factor, points, scale,
                load_label) -> Path:
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    x_values = [r.get(name, math.nan) for r in rows]
    x_scale, x_unit = display_unit(context.probe_unit(), x_values)
    runs, known = _segments(rows, points, name, loads, factor)
    labelled = set()
    few = len(rows) <= 30  # static load steps, short paths: the states themselves shown
    for xs, ys, state in runs:
        label, style, colour = STATES[state]
        if not known:
            label = ("computed states" if summary.get("analysis") != "path"
                     else "path (stability not computed)")
        ax.plot(np.asarray(xs) / x_scale, np.asarray(ys) / scale, style, lw=1.6, color=colour,
                marker="o" if few else None, ms=4, label=None if label in labelled else label)
        labelled.add(label)
    _, load_unit = display_unit(context.load_unit(), loads)
    for k, point in enumerate(points):
        if name not in point.get("probes", {}):
            continue
        harmonic = point["kind"].endswith("(harmonic check)")
        marker, colour = (("D", "tab:green") if harmonic
                          else MARKERS.get(point["kind"], ("x", "k")))
        x, y = point["probes"][name] / x_scale, point["load"] * factor / scale
        text = (f"{point['tag']}: {point['kind']}, "
                f"{_short(point['load'] * factor, scale, load_unit)}")
        if point.get("n"):
            text += f", n = {point['n']}"
        if context.p_cl is not None:
            text += f" ({point['load'] / context.p_cl:.4g} p_cl)"
        ax.plot(x, y, marker, color=colour, ms=8, mec="k", mew=0.6, label=text, zorder=5)
        ax.annotate(point["tag"], (x, y), textcoords="offset points", zorder=6,
                    xytext=(7, 6 if k % 2 == 0 else -14), fontsize=FONT, fontweight="bold")
    _references_on_path(ax, context, name, factor, scale, x_scale, load_unit, rows)
    ax.set_xlabel(with_unit(name, x_unit))
    ax.set_ylabel(load_label)
    ax.set_title(_title(context, f"{summary['scene']}: load path"))
    ax.grid(alpha=0.3)
    _normalised_axis(ax, context, scale)
    _legend(ax, outside=True)
    return _save(fig, Path(directory) / f"load-{name}.png")


def elastica_curve(scene, component: str, sign: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The cantilever elastica (:func:`fenics_kl.references.elastica`) as (tip displacement,
    load) of the scene's strip: ``uz`` the tip deflection (on the side the run buckled to),
    ``ux`` minus the shortening; None for another component."""
    from fenics_kl import references

    k = np.linspace(0.0, 0.8, 200)
    ratio, deflection, shortening = np.array([references.elastica(v) for v in k]).T
    length = scene.geometry["L"]
    values = {"uz": sign * deflection * length, "ux": -shortening * length}.get(component)
    if values is None:
        return None
    return values, ratio * references.euler_cantilever_load(scene)


#: reference curves by the ``[reference]`` value that names their closed form:
#: f(scene, probe component, sign of the computed probe) -> (probe values, loads) or None
REFERENCE_CURVES = {"elastica.critical_load": (elastica_curve, "elastica (Timoshenko & Gere)")}


def _references_on_path(ax, context, probe, factor, scale, x_scale, load_unit,
                        rows=()) -> None:
    """The scene's reference loads (dotted lines), reference probe values at loads (crosses)
    and reference curves (:data:`REFERENCE_CURVES`) on a load-probe plot."""
    scene = context.scene
    component = scene.probes.get(probe, {}).get("component") if scene is not None else None
    drawn = set()
    for ref in context.references:
        name = ref["value"] if isinstance(ref["value"], str) else None
        if name not in REFERENCE_CURVES or name in drawn or component is None:
            continue
        function, label = REFERENCE_CURVES[name]
        last = next((r[probe] for r in reversed(list(rows)) if probe in r), 1.0)
        curve = function(scene, component, -1.0 if last < 0 else 1.0)
        if curve is not None and component != "uz":  # a probe's scale (uz: the run's side)
            curve = (curve[0] * scene.probes[probe].get("scale", 1.0), curve[1])
        if curve is not None:
            drawn.add(name)
            ax.plot(curve[0] / x_scale, curve[1] * factor / scale, "-", color="0.2", lw=3,
                    alpha=0.3, zorder=1, label=f"reference: {label}")
    crosses = []
    for ref in context.references:
        if ref["read"] in ("limit_load", "bifurcation_load"):
            what = "limit" if ref["read"] == "limit_load" else "bifurcation"
            ax.axhline(ref["expected"] * factor / scale, color="0.35", ls=":", lw=1.2,
                       label=f"reference {ref['name']} ({what} {ref['index']}): "
                             f"{_short(ref['expected'] * factor, scale, load_unit)}")
        elif ref["read"] == "probe" and ref["probe"] == probe and ref["at_load"] is not None:
            crosses.append((ref["expected"] / x_scale, ref["at_load"] * factor / scale))
    if crosses:
        xs, ys = zip(*crosses, strict=True)
        ax.plot(xs, ys, "x", color="k", ms=8, mew=1.5, zorder=6,
                label=f"reference values at their loads ({len(crosses)} [reference] entries)")


def _frequencies(directory, summary, context, rows, columns, loads, factor, points, scale,
                 load_label) -> Path:
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
    steps = [r["step"] for r in rows]
    for column in columns:
        values = [r[column] for r in rows]
        left.plot(np.asarray(loads) / scale, values, ".-", ms=3, label=column)
        right.plot(steps, values, ".-", ms=3, label=column)
    for ref in context.references:
        if ref["read"] == "frequency":
            for ax, x in ((left, loads[0] / scale), (right, steps[0])):
                ax.plot(x, ref["expected"], "*", color="k", ms=11, zorder=6,
                        label=f"reference f{ref['index']} {ref['expected']:.5g} Hz")
    for point in points:
        if point["kind"].endswith("(harmonic check)"):
            continue
        left.axvline(point["load"] * factor / scale, color=MARKERS.get(point["kind"],
                     ("", "k"))[1], ls="--", lw=0.8)
        left.annotate(point["tag"], (point["load"] * factor / scale, 1.0),
                      xycoords=("data", "axes fraction"), xytext=(2, -12),
                      textcoords="offset points")
        right.axvline(point["step"] - 0.5, color="0.5", ls="--", lw=0.8)
        right.annotate(point["tag"], (point["step"] - 0.5, 1.0),
                       xycoords=("data", "axes fraction"), xytext=(2, -12),
                       textcoords="offset points")
    for ax, label in ((left, load_label), (right, "path step")):
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel(label)
        ax.set_ylabel("frequency [Hz] (negative: imaginary)")
        ax.grid(alpha=0.3)
        _legend(ax)
    fig.suptitle(_title(context, f"{summary['scene']}: lowest frequencies along the path "
                        "(dashed: critical points)"))
    return _save(fig, Path(directory) / "frequencies.png")


def _harmonics(directory, summary, context, rows, columns, loads, points, scale,
               load_label) -> Path:
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    colours = plt.cm.viridis(np.linspace(0, 0.95, len(columns)))
    x = np.asarray(loads) / scale
    critical_n = next((p["n"] for p in points if p["tag"] == "H1"), None)
    for column, colour in zip(columns, colours, strict=True):
        values = np.array([r.get(column, math.nan) for r in rows])
        first = values[0] if values[0] else 1.0
        n = int(column.removeprefix("omega2_n"))
        ax.plot(x, values / first, "-", color="tab:green" if n == critical_n else colour,
                lw=2.8 if n == critical_n else 1.0, zorder=4 if n == critical_n else 2,
                label=f"n = {n}" + (" (first to cross)" if n == critical_n else ""))
    ax.axhline(0.0, color="k", lw=0.8)
    _, unit = display_unit(context.load_unit(), loads)
    for point in points:
        if not point["kind"].endswith("(harmonic check)") and point["kind"] != "limit":
            continue
        colour = "tab:green" if point["tag"] == "H1" else "tab:red"
        text = f"{point['tag']}: {point['kind']}, {_short(point['load'], scale, unit)}"
        if point.get("n"):
            text += f", n = {point['n']}"
        if context.p_cl is not None:
            text += f" ({point['load'] / context.p_cl:.4g} p_cl)"
        ax.axvline(point["load"] / scale, color=colour, lw=1.2, label=text)
        ax.plot(point["load"] / scale, 0.0, "D" if point["tag"] == "H1" else "o",
                color=colour, mec="k", ms=8, zorder=6)
    for ref in context.references:
        if ref["read"] == "bifurcation_load":
            ax.axvline(ref["expected"] / scale, color="0.35", ls=":", lw=1.5,
                       label=f"reference {ref['name']}: {_short(ref['expected'], scale, unit)}")
    low = min(0.0, np.nanmin([r.get(c, 0.0) / (rows[0].get(c) or 1.0)
                              for r in rows for c in columns]))
    ax.set_ylim(max(low, -0.3), 1.15)
    if context.p_cl is not None:
        ratio = scale / context.p_cl
        top = ax.secondary_xaxis("top", functions=(lambda v: v * ratio, lambda r: r / ratio))
        top.set_xlabel("p / p_cl")
    ax.set_xlabel(load_label)
    ax.set_ylabel("ω²_n / ω²_n(first state)")
    ax.set_title(f"{summary['scene']}: harmonic check (a zero crossing is a bifurcation)")
    ax.grid(alpha=0.3)
    _legend(ax, outside=True)
    return _save(fig, Path(directory) / "harmonics.png")


# -- meridian pictures -----------------------------------------------------------------------

def chosen_states(states: dict[str, dict], count: int) -> list[str]:
    """Labels of the states to draw, in path order: the first and last path states, every
    critical point, and path states evenly spaced in step up to ``count`` in all."""
    steps = sorted((s["step"], label) for label, s in states.items()
                   if label.startswith("step "))
    critical = [label for label in states if label.split()[0] in MARKERS]
    chosen = set(critical) | {steps[0][1], steps[-1][1]} if steps else set(critical)
    spare = max(count - len(chosen), 0)
    if spare and len(steps) > 2:
        for k in np.linspace(0, len(steps) - 1, spare + 2)[1:-1]:
            chosen.add(steps[int(np.rint(k))][1])

    def order(label):  # a critical point lies before the path step that detected it
        return states[label]["step"] - (0.5 if label in critical else 0.0)

    return sorted(chosen, key=order)


def plot_meridian(directory: Path, summary: dict, rows: list[dict], probes: list[str],
                  count: int = 6, scene=None, context: Context | None = None) -> list[Path]:
    """``meridian-profiles.png`` and ``meridian-resultants.png`` from ``meridian.csv``."""
    from fenics_kl.output.meridian import read_meridian

    source = Path(directory) / "meridian.csv"
    if not source.exists():
        return []
    context = context or Context.of(scene)
    states = read_meridian(source)
    modes = {label: state for label, state in states.items() if label.startswith("mode ")}
    states = {label: state for label, state in states.items() if label not in modes}
    if not states:
        return []
    written = plot_meridian_modes(directory, summary, modes, context=context) if modes else []
    chosen = chosen_states(states, count)
    letters = dict(zip(chosen, string.ascii_uppercase, strict=False))
    colours = dict(zip(chosen, plt.cm.viridis(np.linspace(0, 0.9, len(chosen))), strict=True))
    length = context.probe_unit()
    l_scale, l_unit = display_unit(length, [max(np.abs(s["R"]).max() for s in states.values())])
    loads = [r["load"] for r in rows] or [s["load"] for s in states.values()]
    scale, unit = display_unit(context.load_unit(), loads)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
    for label in chosen:
        state = states[label]
        left.plot(np.asarray(state["r"]) / l_scale, np.asarray(state["z"]) / l_scale,
                  color=colours[label],
                  label=f"{letters[label]}: {label}, {_short(state['load'], scale, unit)}")
    left.plot(np.asarray(states[chosen[0]]["R"]) / l_scale,
              np.asarray(states[chosen[0]]["Z"]) / l_scale, "k:", lw=0.8, label="reference")
    left.set_xlabel(with_unit("r", l_unit))
    left.set_ylabel(with_unit("z", l_unit) + ", a scale of its own")
    left.legend(fontsize=FONT - 2)
    left.grid(alpha=0.3)
    left.set_title("meridian profiles")
    probe = probes[0] if probes else None
    if probe is not None and rows:
        p_scale, p_unit = display_unit(context.probe_unit(), [r.get(probe) for r in rows])
        right.plot(np.asarray([r[probe] for r in rows]) / p_scale,
                   np.asarray([r["load"] for r in rows]) / scale, "-", color="0.6")
        by_step = {int(r["step"]): r for r in rows}
        critical = {f"{p['kind']} {i}": p for kind in MARKERS
                    for i, p in enumerate((q for q in summary.get("limit_points", [])
                                           if q["kind"] == kind), start=1)}
        for label in chosen:
            state = states[label]
            point = (critical[label]["probes"].get(probe) if label in critical
                     else by_step.get(state["step"], {}).get(probe))
            if point is None:
                continue
            right.plot(point / p_scale, state["load"] / scale, "o", color=colours[label])
            right.annotate(letters[label], (point / p_scale, state["load"] / scale),
                           textcoords="offset points", xytext=(5, 5))
        for point in critical_tags(summary):
            if point["tag"] == "H1" and probe in point.get("probes", {}):
                right.plot(point["probes"][probe] / p_scale, point["load"] / scale, "D",
                           color="tab:green", mec="k", ms=8,
                           label=f"H1: first bifurcation, n = {point['n']}, "
                                 f"{_short(point['load'], scale, unit)}")
                right.legend(fontsize=FONT - 1)
        right.set_xlabel(with_unit(probe, p_unit))
        right.set_ylabel(with_unit(context.load_name(), unit))
        right.grid(alpha=0.3)
        right.set_title("states on the path")
        _normalised_axis(right, context, scale)
    fig.suptitle(_title(context, f"{summary['scene']}: deformation sequence"))
    path = _save(fig, Path(directory) / "meridian-profiles.png")
    written.append(path)

    shown = [label for label in chosen if label.split()[0] in MARKERS] + [chosen[-1]]
    if len(shown) == 1:  # no critical point: the chosen states past the reference
        shown = chosen[1:] or chosen
    force = context.units.force
    units = ((f"{force}/{length}", f"{force} {length}/{length}") if force
             else (None, None))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, name, res_unit in zip(axes, ("N", "M"), units, strict=True):
        r_scale, res_unit = display_unit(res_unit, [v for label in shown for part in ("ss", "tt")
                                                    for v in states[label][f"{name}_{part}"]])
        for label in dict.fromkeys(shown):
            state = states[label]
            ax.plot(np.asarray(state["s"]) / l_scale, np.asarray(state[f"{name}_ss"]) / r_scale,
                    "-", color=colours[label], label=f"{letters[label]}: {label}")
            ax.plot(np.asarray(state["s"]) / l_scale, np.asarray(state[f"{name}_tt"]) / r_scale,
                    "--", color=colours[label])
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel(with_unit("reference arclength s", l_unit))
        ax.set_ylabel(with_unit(name, res_unit) + " (solid: meridional, dashed: hoop)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=FONT - 2)
    fig.suptitle(_title(context, f"{summary['scene']}: stress resultants along the meridian"))
    path = _save(fig, Path(directory) / "meridian-resultants.png")
    written.append(path)
    return written


def plot_meridian_modes(directory: Path, summary: dict, modes: dict[str, dict],
                        context: Context | None = None) -> list[Path]:
    """``meridian-modes.png``: the reference meridian and each mode added to it, scaled to a
    tenth of the meridian's extent (modal and buckling analyses)."""
    context = context or Context()
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    values = summary.get("frequencies_hz") or summary.get("buckling_factors") or []
    load_unit = context.load_unit()
    unit = "Hz" if summary.get("frequencies_hz") else (load_unit or "(critical load)")
    first = next(iter(modes.values()))
    size = max(np.ptp(first["R"]), np.ptp(first["Z"]))
    l_scale, l_unit = display_unit(context.probe_unit(), [size])
    ax.plot(np.asarray(first["R"]) / l_scale, np.asarray(first["Z"]) / l_scale, "k:", lw=0.8,
            label="reference")
    for k, (label, mode) in enumerate(modes.items()):
        dr, dz = mode["r"] - mode["R"], mode["z"] - mode["Z"]
        scale = 0.1 * size / (np.hypot(dr, dz).max() or 1.0)
        value = f": {values[k]:.5g} {unit}" if k < len(values) else ""
        ax.plot((mode["R"] + scale * dr) / l_scale, (mode["Z"] + scale * dz) / l_scale,
                label=label + value)
    ax.set_xlabel(with_unit("r", l_unit))
    ax.set_ylabel(with_unit("z", l_unit))
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=FONT - 2)
    ax.set_title(f"{summary['scene']}: modes (scaled)")
    return [_save(fig, Path(directory) / "meridian-modes.png")]


# -- the deformed surface --------------------------------------------------------------------

#: a P2 triangle's nodes (dolfinx order: vertices 0 1 2, edges 12 02 01) split into four
SPLIT_P2 = ((0, 5, 4), (1, 3, 5), (2, 4, 3), (3, 4, 5))


def save_surface_state(directory: Path, model, u=None) -> Path | None:
    """``deformed.npz``: points, triangles and displacements ``u`` (a Function of the surface
    model's space; default the model's own) (serial runs: the mesh is not gathered across
    ranks). The points are the reference surface field ``X`` (curved: exact at its nodes, on
    affine cells too); a model of degree >= 2 is drawn in P2, each triangle split in four
    through its edge nodes."""
    from dolfinx import fem

    displacement = model.u if u is None else u
    msh = displacement.function_space.mesh
    if msh.comm.size > 1 or msh.topology.dim != 2:
        return None
    reference = getattr(getattr(model, "disc", None), "X", None)
    own = displacement.function_space.element.basix_element.degree
    degree = 2 if own >= 2 else 1
    space = fem.functionspace(msh, ("Lagrange", degree, (3,)))
    u = fem.Function(space)
    u.interpolate(displacement)
    if reference is not None:
        X = fem.Function(space)
        X.interpolate(reference)
        points = X.x.array.reshape(-1, 3)
    else:
        points = space.tabulate_dof_coordinates()
    cells = np.asarray(space.dofmap.list)
    triangles = (cells if degree == 1
                 else np.concatenate([cells[:, list(t)] for t in SPLIT_P2]))
    path = Path(directory) / "deformed.npz"
    np.savez(path, points=points, triangles=triangles, displacement=u.x.array.reshape(-1, 3))
    return path


def plot_deformed(directory: Path, summary: dict, scene=None,
                  context: Context | None = None) -> list[Path]:
    """``deformed.png`` from ``deformed.npz``: true proportions unless the shell is very
    shallow (then its height is stretched, and the title says by how much)."""
    source = Path(directory) / "deformed.npz"
    if not source.exists():
        return []
    context = context or Context.of(scene)
    data = np.load(source)
    X, triangles, u = data["points"], data["triangles"], data["displacement"]
    size = np.ptp(X, axis=0).max()
    largest = np.linalg.norm(u, axis=1).max()
    factor = 1.0
    # magnify a small displacement to about a tenth of the size (1, 2 or 5 x 10^k), and a
    # shallow shell's to half its height at most (more would turn a cap inside out)
    thin = np.ptp(X, axis=0).min()
    target = min(0.1 * size, 0.5 * thin) if thin > 0.02 * size else 0.1 * size
    if 0 < largest < min(0.05 * size, target):
        wanted = target / largest
        decade = 10 ** np.floor(np.log10(wanted))
        factor = decade * max(m for m in (1, 2, 5) if m * decade <= wanted)
    x = X + factor * u
    l_scale, l_unit = display_unit(context.probe_unit(), [size])
    x = x / l_scale
    u_scale, u_unit = display_unit(context.probe_unit(), [largest])
    fig = plt.figure(figsize=(7, 5.6))
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(left=0.0, right=0.92, bottom=0.12, top=0.9)
    colour = np.linalg.norm(u, axis=1)[triangles].mean(axis=1) / u_scale
    norm = plt.Normalize(colour.min(), colour.max())
    fine = len(triangles) > 600  # edges drawn on coarse meshes only (else they hide the colour)
    ax.add_collection3d(Poly3DCollection(x[triangles], facecolors=plt.cm.viridis(norm(colour)),
                                         edgecolor="none" if fine else "0.3",
                                         linewidth=0.0 if fine else 0.15))
    low, high = x.min(axis=0), x.max(axis=0)
    extent = high - low
    shown = np.maximum(extent, 0.2 * extent.max())  # a flat direction at least 1/5 of the box
    stretch = shown / np.where(extent > 0, extent, 1.0)
    pad = 1e-6 * extent.max()  # the limits are the data's: a flat direction is stretched
    ax.set(xlim=(low[0] - pad, high[0] + pad), ylim=(low[1] - pad, high[1] + pad),
           zlim=(low[2] - pad, high[2] + pad))
    ax.set_box_aspect(shown)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.view_init(elev=28, azim=_azimuth(X, u))
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, shrink=0.5,
                 pad=0.0, aspect=30, orientation="horizontal",
                 label=with_unit("displacement |u|", u_unit))
    load_unit = context.load_unit()
    l_factor, l_unit_load = display_unit(load_unit, [summary.get("load", 0.0)])
    notes = [f"displacement x {factor:g}" if factor != 1 else "",
             *(f"{a} drawn x {s:.3g}" for a, s in zip("xyz", stretch, strict=True)
               if s > 1.01)]
    notes = [n for n in notes if n]
    ax.set_title(_title(context, f"{summary['scene']}: {context.load_name()} "
                        f"{_short(summary.get('load', 0.0), l_factor, l_unit_load)}")
                 + (f"\n({', '.join(notes)})" if notes else ""))
    ax.set_xlabel(with_unit("x", l_unit), labelpad=8)
    ax.set_ylabel(with_unit("y", l_unit), labelpad=8)
    ax.set_zlabel(with_unit("z", l_unit), labelpad=8)
    return [_save(fig, Path(directory) / "deformed.png", tight=False)]


def _azimuth(X: np.ndarray, u: np.ndarray) -> float:
    """The view's azimuth [degrees]: from the side of the largest displacement when it lies
    off the centre (e.g. a vault's free edge, else hidden behind the crown), else -60."""
    centre = 0.5 * (X.min(axis=0) + X.max(axis=0))
    offset = X[np.argmax(np.linalg.norm(u, axis=1))] - centre
    if np.hypot(offset[0], offset[1]) < 0.1 * np.ptp(X, axis=0).max():
        return -60.0
    return float(np.degrees(np.arctan2(offset[1], offset[0])))


# -- a results folder ------------------------------------------------------------------------

def read_path(directory: Path) -> list[dict[str, float]]:
    """The rows of ``DIR/path.csv`` as numbers (empty cells left out)."""
    with open(Path(directory) / "path.csv", newline="") as f:
        return [{k: float(v) for k, v in row.items() if v not in ("", None)}
                for row in csv.DictReader(f)]


def replot(directory: Path, profiles: int = 6) -> list[Path]:
    """Draw every picture of a results folder again from its files."""
    directory = Path(directory)
    summary = json.loads((directory / "summary.json").read_text())
    rows = read_path(directory)
    context = context_of(directory)
    columns = list(rows[0]) if rows else []
    probes = [c for c in columns if c not in NOT_PROBES and not c.endswith("_hz")
              and not c.startswith("omega2_n")]
    written = plot_results(directory, summary, rows, probes,
                           [c for c in columns if c.endswith("_hz")], context=context)
    return (written + plot_meridian(directory, summary, rows, probes, profiles,
                                    context=context)
            + plot_deformed(directory, summary, context=context))


def _save(fig, path: Path, tight: bool = True) -> Path:
    """Lay out, write (100 dpi, cropped to what is drawn) and close a figure."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=100, bbox_inches="tight" if tight else None, pad_inches=0.15)
    plt.close(fig)
    return path


def _legend(ax, outside: bool = False) -> None:
    """One legend entry per label; below the axes when there are many."""
    handles, labels = ax.get_legend_handles_labels()
    unique: dict[str, Any] = dict(zip(labels, handles, strict=True))
    if not unique:
        return
    if outside or len(unique) > 6:
        columns = 1 if len(unique) < 8 else 2
        rows = -(-len(unique) // columns)
        width, height = ax.figure.get_size_inches()
        ax.figure.set_size_inches(width, height + 0.21 * rows + 0.3)
        ax.legend(unique.values(), unique.keys(), loc="upper center", fontsize=FONT - 1,
                  bbox_to_anchor=(0.5, -0.12), ncol=columns,
                  frameon=False)
    else:
        ax.legend(unique.values(), unique.keys(), fontsize=FONT - 1)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="draw the pictures of a results folder again")
    parser.add_argument("directory", type=Path)
    parser.add_argument("--profiles", type=int, default=6, help="states in meridian-profiles")
    arguments = parser.parse_args()
    for written_path in replot(arguments.directory, arguments.profiles):
        print(written_path)
