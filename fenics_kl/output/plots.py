"""Pictures next to the results (matplotlib, written by rank 0 at the end of a run).

* ``load-PROBE.png``: the load against each probe, limit points and bifurcations marked
  (the first non-axisymmetric one, with its wave number, when the harmonic check ran);
* ``frequencies.png``: the lowest frequencies along the path, signed (imaginary ones shown
  negative, as in the paper's Fig. 10), against the load and against the path step;
* surface model: ``deformed.png``, the deformed surface at the last state coloured by the
  displacement's size (magnified when small), from ``deformed.npz`` (vertices, triangles,
  vertex displacements; written at the end of a serial run);
* axisymmetric model (from ``meridian.csv``, :mod:`fenics_kl.output.meridian`):
  ``meridian-profiles.png``, deformed meridians at chosen states lettered A, B, ... along the
  path and where they lie on it (the paper's Fig. 8), and ``meridian-resultants.png``, the
  meridional (solid) and hoop (dashed) resultants N and M along the meridian at the critical
  points and the last state (Fig. 9), and for modal and buckling analyses
  ``meridian-modes.png``, the modes on the reference meridian.

All of them can be drawn again from a results folder:
``python3 -m fenics_kl.output.plots DIR [--profiles N]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import string
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

MARKERS = {"limit": ("o", "tab:red"), "bifurcation": ("s", "tab:purple")}
#: path.csv columns that are not probes
NOT_PROBES = ("step", "load", "structure_load", "negative_eigenvalues")


def plot_results(directory: Path, summary: dict, rows: list[dict], probes: list[str],
                 frequency_columns: list[str]) -> list[Path]:
    """Write the pictures for one run; returns their paths."""
    written = []
    if not rows:
        return written
    # a symmetric part model: the whole structure's load (path.csv ``structure_load``)
    factor = summary.get("structure_load_factor", 1.0)
    whole = "structure_load" in rows[0]
    loads = [r["structure_load"] if whole else r["load"] for r in rows]
    load_label = "structure load (whole structure)" if whole else "load"
    for name in probes:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        ax.plot([r[name] for r in rows], loads, "-", lw=1.5, color="tab:blue", marker=".", ms=3)
        for point in summary.get("limit_points", []):
            marker, colour = MARKERS.get(point["kind"], ("x", "k"))
            ax.plot(point["probes"].get(name), point["load"] * factor, marker, color=colour,
                    ms=8, label=point["kind"])
        harmonic = [b for b in summary.get("bifurcations", []) if (b.get("n") or 0) > 0]
        for point in harmonic[:1]:  # the first non-axisymmetric bifurcation
            ax.plot(point["probes"].get(name), point["load"] * factor, "s", color="tab:purple",
                    ms=7, label=f"first bifurcation, n = {point['n']}")
        _dedupe_legend(ax)
        ax.set_xlabel(name)
        ax.set_ylabel(load_label)
        ax.set_title(summary["scene"])
        ax.grid(alpha=0.3)
        path = _save(fig, directory / f"load-{name}.png")
        written.append(path)
    if frequency_columns:
        fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
        steps = [r["step"] for r in rows]
        for column in frequency_columns:
            values = [r[column] for r in rows]
            left.plot(loads, values, ".-", ms=3, label=column)
            right.plot(steps, values, ".-", ms=3, label=column)
        for ax, label in ((left, load_label), (right, "path step")):
            ax.axhline(0.0, color="k", lw=0.8)
            ax.set_xlabel(label)
            ax.set_ylabel("frequency [Hz] (negative: imaginary)")
            ax.grid(alpha=0.3)
            ax.legend()
        for point in summary.get("limit_points", []):
            left.axvline(point["load"] * factor, color="tab:red", ls="--", lw=0.8)
        fig.suptitle(f"{summary['scene']}: lowest frequencies along the path")
        path = _save(fig, directory / "frequencies.png")
        written.append(path)
    return written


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
                  count: int = 6) -> list[Path]:
    """``meridian-profiles.png`` and ``meridian-resultants.png`` from ``meridian.csv``."""
    from fenics_kl.output.meridian import read_meridian

    source = directory / "meridian.csv"
    if not source.exists():
        return []
    states = read_meridian(source)
    modes = {label: state for label, state in states.items() if label.startswith("mode ")}
    states = {label: state for label, state in states.items() if label not in modes}
    if not states:
        return []
    written = plot_meridian_modes(directory, summary, modes) if modes else []
    chosen = chosen_states(states, count)
    letters = dict(zip(chosen, string.ascii_uppercase, strict=False))
    colours = dict(zip(chosen, plt.cm.viridis(np.linspace(0, 0.9, len(chosen))), strict=True))
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    for label in chosen:
        state = states[label]
        left.plot(state["r"], state["z"], color=colours[label],
                  label=f"{letters[label]}: {label}, load {state['load']:.4g}")
    left.plot(states[chosen[0]]["R"], states[chosen[0]]["Z"], "k:", lw=0.8, label="reference")
    left.set_xlabel("r")
    left.set_ylabel("z (scale of its own)")
    left.legend(fontsize=7)
    left.grid(alpha=0.3)
    left.set_title("meridian profiles")
    probe = probes[0] if probes else None
    if probe is not None:
        right.plot([r[probe] for r in rows], [r["load"] for r in rows], "-", color="0.6")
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
            right.plot(point, state["load"], "o", color=colours[label])
            right.annotate(letters[label], (point, state["load"]), textcoords="offset points",
                           xytext=(5, 5))
        right.set_xlabel(probe)
        right.set_ylabel("load")
        right.grid(alpha=0.3)
        right.set_title("states on the path")
    fig.suptitle(f"{summary['scene']}: deformation sequence")
    path = _save(fig, directory / "meridian-profiles.png")
    written.append(path)

    shown = [label for label in chosen if label.split()[0] in MARKERS] + [chosen[-1]]
    if len(shown) == 1:  # no critical point: the chosen states past the reference
        shown = chosen[1:] or chosen
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (name, unit) in zip(axes, (("N", "N/m"), ("M", "N m/m")), strict=True):
        for label in dict.fromkeys(shown):
            state = states[label]
            ax.plot(state["s"], state[f"{name}_ss"], "-", color=colours[label],
                    label=f"{letters[label]}: {label}")
            ax.plot(state["s"], state[f"{name}_tt"], "--", color=colours[label])
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("reference arclength s")
        ax.set_ylabel(f"{name} [{unit}] (solid: meridional, dashed: hoop)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{summary['scene']}: stress resultants along the meridian")
    path = _save(fig, directory / "meridian-resultants.png")
    written.append(path)
    return written


def save_surface_state(directory: Path, model, u=None) -> Path | None:
    """``deformed.npz``: vertices, triangles and vertex displacements ``u`` (a Function of the
    surface model's space; default the model's own) (serial runs: the mesh is not gathered
    across ranks)."""
    from dolfinx import fem

    displacement = model.u if u is None else u
    msh = displacement.function_space.mesh
    if msh.comm.size > 1 or msh.topology.dim != 2:
        return None
    vertices = fem.functionspace(msh, ("Lagrange", 1, (3,)))
    u = fem.Function(vertices)
    u.interpolate(displacement)
    path = directory / "deformed.npz"
    np.savez(path, points=vertices.tabulate_dof_coordinates(),
             triangles=np.asarray(vertices.dofmap.list),  # vertex nodes of each cell
             displacement=u.x.array.reshape(-1, 3))
    return path


def plot_deformed(directory: Path, summary: dict) -> list[Path]:
    """``deformed.png`` from ``deformed.npz``."""
    source = directory / "deformed.npz"
    if not source.exists():
        return []
    data = np.load(source)
    X, triangles, u = data["points"], data["triangles"], data["displacement"]
    size = np.ptp(X, axis=0).max()
    largest = np.linalg.norm(u, axis=1).max()
    factor = 1.0
    if 0 < largest < 0.05 * size:  # magnify to about a tenth of the size: 1, 2 or 5 x 10^k
        wanted = 0.1 * size / largest
        decade = 10 ** np.floor(np.log10(wanted))
        factor = decade * max(m for m in (1, 2, 5) if m * decade <= wanted)
    x = X + factor * u
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    colour = np.linalg.norm(u, axis=1)[triangles].mean(axis=1)
    norm = plt.Normalize(colour.min(), colour.max())
    ax.add_collection3d(Poly3DCollection(x[triangles], facecolors=plt.cm.viridis(norm(colour)),
                                         edgecolor="0.25", linewidth=0.1))
    low, high = x.min(axis=0), x.max(axis=0)
    ax.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), zlim=(low[2], high[2]))
    ax.set_box_aspect(high - low + 1e-3 * size)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, shrink=0.6,
                 label="|u|")
    ax.set_title(f"{summary['scene']}: load {summary.get('load', 0.0):.4g}"
                 + (f", displacement x {factor:g}" if factor != 1 else ""))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    path = _save(fig, directory / "deformed.png")
    return [path]


def plot_meridian_modes(directory: Path, summary: dict, modes: dict[str, dict]) -> list[Path]:
    """``meridian-modes.png``: the reference meridian and each mode added to it, scaled to a
    tenth of the meridian's extent (modal and buckling analyses)."""
    fig, ax = plt.subplots(figsize=(6, 5))
    values = summary.get("frequencies_hz") or summary.get("buckling_factors") or []
    unit = "Hz" if summary.get("frequencies_hz") else "(critical load)"
    first = next(iter(modes.values()))
    size = max(np.ptp(first["R"]), np.ptp(first["Z"]))
    ax.plot(first["R"], first["Z"], "k:", lw=0.8, label="reference")
    for k, (label, mode) in enumerate(modes.items()):
        dr, dz = mode["r"] - mode["R"], mode["z"] - mode["Z"]
        scale = 0.1 * size / (np.hypot(dr, dz).max() or 1.0)
        value = f": {values[k]:.5g} {unit}" if k < len(values) else ""
        ax.plot(mode["R"] + scale * dr, mode["Z"] + scale * dz, label=label + value)
    ax.set_xlabel("r")
    ax.set_ylabel("z")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{summary['scene']}: modes (scaled)")
    path = _save(fig, directory / "meridian-modes.png")
    return [path]


def replot(directory: Path, profiles: int = 6) -> list[Path]:
    """Draw every picture of a results folder again from its files."""
    summary = json.loads((directory / "summary.json").read_text())
    with open(directory / "path.csv", newline="") as f:
        rows = [{k: float(v) for k, v in row.items() if v != ""} for row in csv.DictReader(f)]
    columns = list(rows[0]) if rows else []
    probes = [c for c in columns if c not in NOT_PROBES and not c.endswith("_hz")]
    written = plot_results(directory, summary, rows, probes,
                           [c for c in columns if c.endswith("_hz")])
    return (written + plot_meridian(directory, summary, rows, probes, profiles)
            + plot_deformed(directory, summary))


def _save(fig, path: Path) -> Path:
    """Lay out, write (100 dpi) and close a figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _dedupe_legend(ax) -> None:
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    if unique:
        ax.legend(unique.values(), unique.keys())


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="draw the pictures of a results folder again")
    parser.add_argument("directory", type=Path)
    parser.add_argument("--profiles", type=int, default=6, help="states in meridian-profiles")
    arguments = parser.parse_args()
    for written_path in replot(arguments.directory, arguments.profiles):
        print(written_path)
