# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A thickness sweep through the Python API: the clamped circular plate
#
# A circular plate of radius $a = 0.1$ m, clamped at its edge, under a uniform pressure $q$.
# For small deflections Kirchhoff plate theory gives the centre deflection in closed form
# (Timoshenko & Woinowsky-Krieger, *Theory of Plates and Shells*, Art. 62):
#
# $$w_0 = \frac{q a^4}{64 D}, \qquad D = \frac{E h^3}{12(1-\nu^2)},$$
#
# so at a fixed load $w_0 \propto h^{-3}$. The finite-deformation shell model contains the
# plate as its small-load limit: at $q = 5$ Pa the deflection of the thinnest plate below is
# about $10^{-3} h$, and the membrane stiffening, of relative size $(w_0/h)^2$, is below
# $10^{-5}$.
#
# The sweep changes one scene value at a time with `Scene.with_values`, which returns a new,
# fully validated scene (the original is left as it is), and runs each with `fenics_kl.run`,
# which writes nothing and returns a `Result`. The scene is `scenes/clamped-plate.toml`, an
# axisymmetric (meridian) model: each run takes a fraction of a second.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import fenics_kl
from fenics_kl import references

#: the shipped scenes, beside this folder (as a notebook: the folder it was opened in)
SCENES = Path(globals().get("__file__", "demo")).resolve().parent.parent / "scenes"
#: where the figure goes: $FENICS_KL_DEMO_OUT, else the current directory
OUT = Path(os.environ.get("FENICS_KL_DEMO_OUT", "."))

# %% [markdown]
# ## The base scene and the sweep
#
# One load step, $q = 5$ Pa (the scene's first step), for thicknesses from 1 mm
# ($a/h = 100$) to 4 mm ($a/h = 25$; Kirchhoff–Love theory has no transverse shear, so
# the closed form holds for it too).

# %%
plate = fenics_kl.load(SCENES / "clamped-plate.toml")
q = plate.solver["load_steps"][0]
thicknesses = np.array([1.0, 1.5, 2.0, 3.0, 4.0]) * 1e-3

computed, closed_form = [], []
for h in thicknesses:
    scene = plate.with_values({"material.thickness": float(h),
                               "solver.load_steps": [q],
                               "loads.pressure.magnitude": q})
    result = fenics_kl.run(scene)
    assert result.converged, f"h = {h}: the static solve did not converge"
    computed.append(result.path["w_center"][-1])
    # q a^4 / (64 D) for this scene's own thickness, load and material
    closed_form.append(references.expected(scene.references["linear_centre"], scene))
    print(f"h = {h * 1e3:.1f} mm: w0 = {computed[-1]:.6e} m, "
          f"q a^4/(64 D) = {closed_form[-1]:.6e} m, w0/h = {computed[-1] / h:.2e}")
computed, closed_form = np.array(computed), np.array(closed_form)

# %% [markdown]
# ## The result
#
# On logarithmic axes the deflection is a straight line of slope $-3$.

# %%
slope = np.polyfit(np.log(thicknesses), np.log(computed), 1)[0]
print(f"slope of log w0 against log h: {slope:.6f}")
fig, ax = plt.subplots(figsize=(5, 4))
ax.loglog(thicknesses * 1e3, closed_form * 1e3, "-", c="gray", label="$q a^4 / 64 D$")
ax.loglog(thicknesses * 1e3, computed * 1e3, "o", label="fenics-kl (axisymmetric)")
ax.set(xlabel="thickness $h$ [mm]", ylabel="centre deflection $w_0$ [mm]",
       title=f"clamped plate, q = {q:g} Pa")
ax.legend()
fig.tight_layout()
OUT.mkdir(parents=True, exist_ok=True)
figure = OUT / "thickness_sweep.png"
fig.savefig(figure, dpi=120)
print(f"figure: {figure}")

# %% [markdown]
# ## Check against the closed form
#
# The discretisation (30 cubic elements) is far finer than needed for this smooth
# deflection, so what is left is the membrane stiffening, $O((w_0/h)^2) \le 1.5\cdot10^{-6}$
# here: every thickness must agree with $q a^4/64D$ within $10^{-5}$ relative (the
# tolerance of the scene's own `linear_centre` reference).

# %%
RTOL = 1e-5
error = np.abs(computed - closed_form) / closed_form
assert np.all(error <= RTOL), f"relative errors {error} exceed {RTOL}"
print(f"largest relative error {error.max():.2e} (tolerance {RTOL:g})")
