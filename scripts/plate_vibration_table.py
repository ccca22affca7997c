"""The paper's Table 3 from the meridian model: axisymmetric vibration of a clamped circular plate.

    scripts/debian-run python3 scripts/plate_vibration_table.py [--elements 4 8 16 32 64]

Scene ``scenes/plate-vibration.toml`` (a = 0.1 m, h = 1 mm, E = 70 GPa, nu = 0.3,
rho = 2700 kg/m^3), cubic elements. The exact values are computed here, not typed: the roots
``x = ka`` of the clamped-plate characteristic equation (seed eq. (63), Leissa, Vibration of
Plates, NASA SP-160, sec. 2.1.1)

    J0(x) I1(x) + I0(x) J1(x) = 0,

with scipy.special's Bessel functions and Brent's method (``fenics_kl.references``); then
``omega = x^2 / a^2 sqrt(D / (rho h))``. Published roots (Leissa): 3.1962, 6.3064, 9.4395.
"""

from __future__ import annotations

import argparse
import math
import time
import tomllib
from pathlib import Path

import numpy as np
from scipy import special

from fenics_kl.references import LEISSA_ROOTS, clamped_plate_roots

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "plate-vibration.toml"


def characteristic(x: float) -> float:
    """``J0(x) I1(x) + I0(x) J1(x)``: zero at the axisymmetric clamped-plate frequencies."""
    return float(special.j0(x) * special.i1(x) + special.i0(x) * special.j1(x))


def plate_data() -> dict:
    return tomllib.loads(SCENE.read_text())


def exact_frequencies_hz(count: int = 3) -> np.ndarray:
    """``omega / 2 pi`` of the scene's plate from the computed roots."""
    data = plate_data()
    m, a = data["material"], data["geometry"]["radius"]
    rigidity = m["E"] * m["thickness"] ** 3 / (12 * (1 - m["nu"] ** 2))
    roots = clamped_plate_roots(count)
    return roots**2 / a**2 * math.sqrt(rigidity / (m["rho"] * m["thickness"])) / (2 * math.pi)


def model_frequencies_hz(elements: int, count: int = 3, **mesh) -> np.ndarray:
    """Lowest frequencies of ``K - omega^2 M`` at zero load, meridian model of the scene."""
    from fenics_kl.models.build import build_model
    from fenics_kl.models.problem import ShellProblem
    from fenics_kl.scene import parse_scene
    from fenics_kl.solvers.stability import StabilityMonitor

    data = plate_data()
    data["mesh"].update({"elements": elements, **mesh})
    problem = ShellProblem(build_model(parse_scene(data, str(SCENE))))
    x = problem.create_vector()
    x.set(0.0)
    return StabilityMonitor(problem, nev=count).spectrum(x, 0.0).frequencies[:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32, 64])
    args = parser.parse_args()
    roots = clamped_plate_roots(3)
    exact = exact_frequencies_hz(3)
    print("Clamped circular plate, axisymmetric modes (seed Table 3); relative error in ()")
    print("roots ka computed: " + ", ".join(f"{r:.6f}" for r in roots)
          + "   published: " + ", ".join(f"{r:.4f}" for r in LEISSA_ROOTS))
    header = f"{'elements':>8}" + "".join(f"{f'f{i + 1} [Hz]':>26}" for i in range(3))
    print(header)
    for n in args.elements:
        start = time.perf_counter()
        f = model_frequencies_hz(n)
        cells = "".join(f"{v:>12.4f} ({v / e - 1:+.2e})" for v, e in zip(f, exact, strict=True))
        print(f"{n:>8}{cells}   [{time.perf_counter() - start:.1f} s]")
    print(f"{'exact':>8}" + "".join(f"{e:>12.4f}{'':14}" for e in exact))


if __name__ == "__main__":
    main()
