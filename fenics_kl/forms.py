"""How the package's UFL forms are summed and JIT-compiled (one place for the options)."""

from __future__ import annotations

from collections.abc import Sequence

import ufl

#: C compiler options of the JIT: -O1 keeps the compiler's time on the large tangent kernels
#: bounded while assembly stays fast (-O2 compiles the surface tangent 2.6 times longer for a
#: 5 % faster assembly); -g0 because Python's default flags ask for debug information, whose
#: variable tracking took 60 % of the tangent's compilation (``scripts/bench.py``).
JIT_OPTIONS = {"cffi_extra_compile_args": ["-O1", "-g0"], "cffi_libraries": ["m"]}


def sum_forms(forms: Sequence[ufl.Form]) -> ufl.Form:
    """One form of the integrals of ``forms``: ``a + b + c`` builds, and analyses (UFL
    extracts the constants of every new form), each partial sum."""
    return ufl.Form([integral for form in forms for integral in form.integrals()])
