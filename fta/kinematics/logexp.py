"""Polynomial log and exp that vectorize where libm calls do not (as ``trig.sincos`` does).

fdlibm's ``e_log.c`` and ``e_exp.c``: the argument is split into a power of two and a reduced
part by its bits (``log``) or by the nearest multiple of ln 2 (``exp``), and a minimax
polynomial in the reduced part does the rest; about 1 ulp. The special cases libm handles
(zero, negative, subnormal, inf, NaN arguments; exp's overflow and underflow) are left out:
each function states its domain, and a loop over samples then runs without a branch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from fta.kinematics.layout import FASTMATH

EXP_RANGE = 708.0
""":func:`exp` is valid for ``|x| <= EXP_RANGE`` (its result a normal double)."""

# fdlibm's ln2_hi (its low 32 bits zero, so k * _LN2_HI is exact for |k| < 2**21) and ln2_lo
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5 = 2.222219843214978396e-01, 1.818357216161805012e-01
_LG6, _LG7 = 1.531383769920937332e-01, 1.479819860511658591e-01
_P1, _P2, _P3 = 1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05
_P4, _P5 = -1.65339022054652515390e-06, 4.13813679705723846039e-08
_ROUND = 6755399441055744.0  # 1.5 * 2**52: (x + _ROUND) - _ROUND rounds x to an integer
_MANTISSA = np.int64(0x000FFFFFFFFFFFFF)


def _bits_of(typingctx, x):  # pragma: no cover - compiled
    """The bits of a double as an int64 (an LLVM bitcast: free, and it vectorizes)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


def _double_of(typingctx, i):  # pragma: no cover - compiled
    """The double whose bits are the int64 ``i`` (the inverse of :func:`_bits_of`)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


# numba intrinsics (callable in compiled code only), opaque to mypy
_bits = cast(Callable[[Any], Any], intrinsic(_bits_of))
_double = cast(Callable[[Any], Any], intrinsic(_double_of))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def log(x):  # pragma: no cover - compiled
    """Natural log of a positive, normal, finite double, to about 1 ulp.

    ``x = 2^k (1 + f)`` with ``1 + f`` in [sqrt(2)/2, sqrt(2)) (read off x's bits),
    ``s = f / (2 + f)``, ``log(1 + f) = 2 s + s R(s^2)`` with fdlibm's minimax ``R``.
    """
    bits = _bits(np.float64(x))
    hx = (bits >> 32) & 0x000FFFFF  # the high word's mantissa bits
    i = (hx + 0x95F64) & 0x100000  # set when 1.mantissa >= sqrt(2): halve it, k + 1
    k = (bits >> 52) - 1023 + (i >> 20)
    f = _double((bits & _MANTISSA) | ((i ^ 0x3FF00000) << 32)) - 1.0
    s = f / (2.0 + f)
    dk = np.float64(k)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    r = t2 + t1
    hfsq = 0.5 * f * f
    # fdlibm's two forms of the same sum, each accurate where it is used
    near = dk * _LN2_HI - ((hfsq - (s * (hfsq + r) + dk * _LN2_LO)) - f)
    far = dk * _LN2_HI - ((s * (f - r) - dk * _LN2_LO) - f)
    return near if ((hx - 0x6147A) | (0x6B851 - hx)) > 0 else far


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def exp(x):  # pragma: no cover - compiled
    """e^x for ``|x| <= EXP_RANGE``, to about 1 ulp.

    ``x = k ln 2 + r`` with ``|r| <= ln 2 / 2`` (``k`` the nearest integer to ``x / ln 2``),
    ``e^r = 1 + 2 r / (2 - c)`` with fdlibm's minimax ``c = r - r^2 P(r^2)``, and ``2^k``
    added to the result's exponent bits.
    """
    k = (x * _INV_LN2 + _ROUND) - _ROUND
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return _double(_bits(y) + (np.int64(k) << 52))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def log_array(x, out):  # pragma: no cover - compiled
    """Elementwise :func:`log` of a 1-D array (exposed for tests)."""
    for i in range(x.shape[0]):
        out[i] = log(x[i])


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def exp_array(x, out):  # pragma: no cover - compiled
    """Elementwise :func:`exp` of a 1-D array (exposed for tests)."""
    for i in range(x.shape[0]):
        out[i] = exp(x[i])
