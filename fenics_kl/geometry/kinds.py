"""The geometry kinds: per ``([scene] model, [geometry] kind)`` its scene keys and the names of
its boundaries, declared once here (the same kind name, e.g. ``spherical_cap``, serves both
models). Scene validation (:func:`fenics_kl.geometry.validate_geometry`) reads them before
anything is built; the generators (:mod:`.meridians`, :mod:`.surfaces`) build the kind.
"""

from __future__ import annotations

from dataclasses import dataclass

from fenics_kl.schema import Key, Real


@dataclass(frozen=True)
class GeometryKind:
    model: str
    parameters: dict[str, Key]
    boundaries: tuple[str, ...] | None  # None: named by the mesh file's physical groups


CAP = {
    "R": Key(Real, above=0, help="sphere radius"),
    "a": Key(Real, None, above=0, help="base radius"),
    "lambda": Key(Real, None, above=0, help="shallowness [12(1-nu^2)]^(1/4) a / sqrt(R h)"),
    "imperfection": Key(dict, None, help="imperfect reference surface (axisymmetric model)"),
}

#: ``[geometry] imperfection`` of a spherical cap: an axisymmetric dimple of the stress-free
#: reference, moved inwards along the normal by ``delta (1 - (r/b)^2)^2``, ``b = width a``
IMPERFECTION = {
    "shape": Key(str, choices=("dimple",)),
    "amplitude": Key(Real, help="delta / h: apex offset over the thickness (> 0 inwards)"),
    "width": Key(Real, 1.0, above=0, maximum=1, help="dimple radius over the base radius a"),
}

#: ``[geometry] fraction``: the part of the whole structure a model represents (reported;
#: derived from the symmetry planes when not stated)
FRACTION = {"fraction": Key(Real, None, above=0, maximum=1,
                            help="fraction of the whole structure modelled (default: 2^-n for "
                                 "n symmetry planes)")}

KINDS: dict[tuple[str, str], GeometryKind] = {
    ("axisymmetric", "disk"): GeometryKind(
        "axisymmetric", {"radius": Key(Real, above=0)}, ("edge",)
    ),
    ("axisymmetric", "spherical_cap"): GeometryKind("axisymmetric", CAP, ("edge",)),
    ("axisymmetric", "cylinder"): GeometryKind(
        "axisymmetric",
        {"R": Key(Real, above=0), "L": Key(Real, above=0)},
        ("bottom", "top"),
    ),
    ("axisymmetric", "meridian"): GeometryKind(
        "axisymmetric",
        {"points": Key(list, None, help="[[r, z], ...] along the meridian, r = 0 first for a pole"),
         "gmsh": Key(str, None, help=".geo/.msh file of a curve in the x-y plane (x = r, y = z)")},
        ("start", "end"),
    ),
}

positive = {"above": 0}
symmetry = Key(list, None, help="coordinate planes cutting a symmetric model: x (the "
                                "plane x = 0), y, z; e.g. [\"x\", \"y\"] for a quarter")
SURFACE_KEYS: dict[str, dict[str, Key]] = {
    "rectangular_plate": {"Lx": Key(Real, **positive), "Ly": Key(Real, **positive),
                          "symmetry": symmetry},
    "strip": {"L": Key(Real, **positive), "b": Key(Real, **positive)},
    "circular_plate": {"radius": Key(Real, **positive), "quarter": Key(bool, False),
                       "symmetry": symmetry},
    "spherical_cap": {
        "R": Key(Real, **positive), "a": Key(Real, None, **positive),
        "lambda": Key(Real, None, **positive), "quarter": Key(bool, False),
        "symmetry": symmetry,
    },
    "hemisphere": {"R": Key(Real, **positive), "hole": Key(Real, 0.0, minimum=0),
                   "quarter": Key(bool, False), "symmetry": symmetry},
    "cylinder": {"R": Key(Real, **positive), "L": Key(Real, **positive),
                 "angle": Key(Real, 360.0, **positive, maximum=360), "symmetry": symmetry},
    "scordelis_lo": {"R": Key(Real, 25.0, **positive), "L": Key(Real, 50.0, **positive),
                     "angle": Key(Real, 40.0, **positive), "quarter": Key(bool, True)},
    "slit_annulus": {"inner": Key(Real, 6.0, **positive), "outer": Key(Real, 10.0, **positive)},
    "gmsh": {"path": Key(str, help=".geo or .msh file with named physical curves")},
}

#: boundary names of each kind (all variants: full and quarter models)
BOUNDARIES: dict[str, tuple[str, ...] | None] = {
    "rectangular_plate": ("left", "right", "bottom", "top", "symmetry_x", "symmetry_y"),
    "strip": ("root", "tip", "side0", "side1"),
    "circular_plate": ("edge", "symmetry_x", "symmetry_y"),
    "spherical_cap": ("edge", "symmetry_x", "symmetry_y"),
    "hemisphere": ("equator", "hole", "symmetry_x", "symmetry_y"),
    "cylinder": ("end0", "end1", "edge0", "edge1", "end", "edge", "symmetry_x", "symmetry_y",
                 "symmetry_z"),
    "scordelis_lo": ("symmetry_x", "symmetry_y", "diaphragm", "free", "diaphragm0", "diaphragm1",
                     "free0", "free1"),
    "slit_annulus": ("slit0", "slit1", "inner", "outer"),
    "gmsh": None,
}

KINDS.update({("surface", kind): GeometryKind("surface", parameters, BOUNDARIES[kind])
              for kind, parameters in SURFACE_KEYS.items()})
