"""How the package's UFL forms are summed and JIT-compiled (one place for the options)."""

from __future__ import annotations

from collections.abc import Sequence

import ufl

#: C compiler options of the JIT. A tangent kernel is one function of tens of thousands of
#: statements (the interior-edge term's second derivative), and at -O1 gcc spent most of
#: its time in register allocation and the RTL combiner on it. ``ira-simple-lra-insn-threshold``
#: (in thousands of instructions) hands functions larger than that to gcc's simple local
#: register allocator, and ``max-combine-insns=2`` lets the combiner try pairs only (turning
#: it off, ``-fdisable-rtl-combine``, saves a little more but prints a note at every
#: compilation). The kernels assemble as fast (bit-identical matrices) and the clamped
#: plate's residual and tangent compile 2.5 times faster (``scripts/bench.py``,
#: ``surface_jit_cold_s``). -O2 compiles them 5 times longer (gcc's alias walk) for a 12 %
#: faster tangent. -g0 because Python's default flags ask for debug information, whose
#: variable tracking took 60 % of the compilation.
JIT_OPTIONS = {
    "cffi_extra_compile_args": ["-O1", "-g0", "--param=ira-simple-lra-insn-threshold=10",
                                "--param=max-combine-insns=2"],
    "cffi_libraries": ["m"],
}


def sum_forms(forms: Sequence[ufl.Form]) -> ufl.Form:
    """One form of the integrals of ``forms``: ``a + b + c`` builds, and analyses (UFL
    extracts the constants of every new form), each partial sum."""
    return ufl.Form([integral for form in forms for integral in form.integrals()])
