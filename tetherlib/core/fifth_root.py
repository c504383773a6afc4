"""The step-size controller's power ``error_norm ** ERROR_EXPONENT`` in vector arithmetic, bit for bit libm's ``pow``.

The controller (:func:`~tetherlib.core.stepper._grown_step`, :func:`~tetherlib.core.stepper._shrunk_step`) raises
the error norm x of every step attempt to the power e = ``-1.0 / 5.0`` (the double nearest −1/5, which is −1/5 − d,
d = 2⁻⁵⁶ · 0.8 ≈ 1.11e-17).  numba calls libm's ``pow`` for it, one lane at a time: about an eighth of a map's CPU
time in the lane kernel (:mod:`~tetherlib.core.lanes`).  :func:`power_of_error` computes the same value with
arithmetic that LLVM turns into vector instructions for four lanes together (it is inlined into the loop over the
lanes, ``always_inline``), or says that it cannot vouch for the last bit (then the lane calls ``pow`` as before):

1. x = m · 2ᵏ (m in [1, 2), from x's bits), k = 5q + s (s in 0…4), X = m · 2ˢ in [1, 32): x^(−1/5) = X^(−1/5) · 2⁻ᵠ;
2. y₀ = p(m) · 2^(−s/5), p a degree-7 polynomial (relative error ≤ 1.8e-7);
3. ρ = 1 − X y₀⁵ in double-double arithmetic (Dekker's exact products), so X^(−1/5) = y₀ (1 − ρ)^(−1/5) =
   y₀ (1 + ρ/5 + 3ρ²/25 + 11ρ³/125 + 44ρ⁴/625 + …), and x^e = x^(−1/5) · (1 − d ln x + …), ln x ≈ (k + m − 1) ln 2;
4. the correction δ = y₀ (that series − 1 − d ln x) added to y₀ with its rounding error kept (Fast2Sum): the sum z
   and the distance r of the exact value from z.  The error of y₀ + δ against x^e is below 0.01 ulp (the ρ⁵ term
   < 1e-30; ln x off by at most 0.06, which moves x^e by < 7e-19 of itself; the products exact).

Where |r| < 0.417 ulp of z (that is, z + 1.2 r rounds to z), the exact value is at least 0.08 ulp from the midpoint
between z and its neighbour.  glibc's ``pow`` (since 2.28; ARM's optimized-routines) errs by at most 0.54 ulp,
0.04 beyond its final rounding, so it rounds to z too: then z · 2⁻ᵠ *is* ``pow(x, e)``.  Otherwise (about one
value in six), and for x outside [2⁻¹⁰⁰⁰, 2¹⁰⁰⁰] (0, ∞, NaN included), the second value returned is 0.0 and the
caller uses ``pow``.  ``tests/test_fifth_root.py`` checks the claim against ``**`` on millions of values.
"""

from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import config
from numba.extending import intrinsic
from numba.types import UniTuple, float64, int64

from .kernel import kernel
from .stepper import ERROR_EXPONENT

if ERROR_EXPONENT != -1.0 / 5.0:
    raise ImportError(f"tetherlib.core.fifth_root computes x ** (-1.0 / 5.0), not x ** {ERROR_EXPONENT!r}")

BEYOND_FIFTH = float(Fraction(-ERROR_EXPONENT) - Fraction(1, 5))
"""d = −e − 1/5: how far the double e lies beyond −1/5 (1.11e-17)."""
P = (0.9221078731157076, -0.12294760787599156, 0.04918454332483524, -0.024049684117202277, 0.012705495568363284,
     -0.007080692912762455, 0.004930010176673149, -0.002996195609334252)
"""Coefficients of p(t) ≈ (1.5 + t)^(−1/5) on t in [−0.5, 0.5] (the Chebyshev fit of degree 7, in powers of t)."""
TWO_TO_MINUS_FIFTHS = tuple(2.0 ** (-s / 5) for s in range(5))
"""2^(−s/5), s = 0…4 (to double precision; step 3 makes up for any error in y₀)."""
SPLIT = 134217729.0
"""2²⁷ + 1: Veltkamp's splitting constant, for exact products without FMA."""
LN2 = 0.6931471805599453
MANTISSA_BITS, ONE_BITS, TWO52_BITS = 0x000FFFFFFFFFFFFF, 0x3FF0000000000000, 0x4330000000000000
ROUNDING_MAGIC, ROUNDING_MAGIC_BITS = 6755399441055744.0, 0x4338000000000000
"""1.5 · 2⁵²: a small integer q in a double, plus this, has q in the low bits of its pattern."""
MARGIN = 1.2
"""z + MARGIN · r == z: the rounding is vouched for (|r| < 0.417 ulp of z)."""

if config.DISABLE_JIT:  # plain Python: the bit patterns through numpy
    def float_bits(x):
        return int(np.float64(x).view(np.int64))

    def bits_float(i):
        return float(np.int64(i).view(np.float64))
else:
    @intrinsic
    def float_bits(typingctx, x):
        """The IEEE bit pattern of the float64 ``x`` as an int64 (a bitcast: no instruction)."""
        return int64(float64), lambda context, builder, signature, args: builder.bitcast(args[0], ir.IntType(64))

    @intrinsic
    def bits_float(typingctx, i):
        """The float64 of bit pattern ``i`` (int64)."""
        return float64(int64), lambda context, builder, signature, args: builder.bitcast(args[0], ir.DoubleType())


@kernel(UniTuple(float64, 2)(float64, float64))
def _exact_product(a, b):
    """(p, e): p = fl(a·b) and e = a·b − p exactly (Dekker's product, Veltkamp's splitting; no FMA)."""
    p = a * b
    c = SPLIT * a
    a_high = c - (c - a)
    a_low = a - a_high
    c = SPLIT * b
    b_high = c - (c - b)
    b_low = b - b_high
    return p, ((a_high * b_high - p) + a_high * b_low + a_low * b_high) + a_low * b_low


@kernel(UniTuple(float64, 2)(float64), always_inline=True)
def power_of_error(x):
    """``(x ** ERROR_EXPONENT, 1.0)`` where that is vouched for bit for bit, else ``(anything, 0.0)`` (module docstring).

    Straight code, branch-free (selects only), so that a loop over the lanes becomes vector instructions.
    """
    bits = float_bits(x)
    k = (bits_float(((bits >> 52) & 0x7FF) | TWO52_BITS) - 4503599627370496.0) - 1023.0  # x's unbiased exponent
    m = bits_float((bits & MANTISSA_BITS) | ONE_BITS)  # in [1, 2)
    q_shifted = (k - 2.0) / 5.0 + ROUNDING_MAGIC  # q = ⌊k/5⌋ = round((k − 2)/5), in the low bits
    q = q_shifted - ROUNDING_MAGIC
    s = k - 5.0 * q
    two_s = 1.0 if s == 0.0 else (2.0 if s == 1.0 else (4.0 if s == 2.0 else (8.0 if s == 3.0 else 16.0)))
    root_s = (TWO_TO_MINUS_FIFTHS[0] if s == 0.0 else (TWO_TO_MINUS_FIFTHS[1] if s == 1.0 else (
        TWO_TO_MINUS_FIFTHS[2] if s == 2.0 else (TWO_TO_MINUS_FIFTHS[3] if s == 3.0 else TWO_TO_MINUS_FIFTHS[4]))))
    big_x = m * two_s  # exact: X in [1, 32)
    t = m - 1.5
    t2 = t * t
    y = (((P[0] + P[1] * t) + t2 * (P[2] + P[3] * t)) + (t2 * t2) * ((P[4] + P[5] * t) + t2 * (P[6] + P[7] * t)))
    y = y * root_s
    # ρ = 1 − X y⁵, the products in double-double.
    a_high, a_low = _exact_product(y, y)
    b_high, b_low = _exact_product(a_high, a_high)
    b_low = b_low + 2.0 * a_high * a_low
    c_high, c_low = _exact_product(b_high, y)
    c_low = c_low + b_low * y
    d_high, d_low = _exact_product(c_high, big_x)
    d_low = d_low + c_low * big_x
    rho = (1.0 - d_high) - d_low
    series = rho * (0.2 + rho * (0.12 + rho * (0.088 + rho * 0.0704)))
    delta = y * (series - BEYOND_FIFTH * ((k + (m - 1.0)) * LN2))
    z = y + delta
    rest = delta - (z - y)  # Fast2Sum: y + δ = z + rest exactly (|δ| < |y|)
    vouched = (z + MARGIN * rest == z) & (k > -1000.0) & (k < 1000.0)  # &: no branches
    scale = bits_float((1023 - (float_bits(q_shifted) - ROUNDING_MAGIC_BITS)) << 52)  # 2⁻ᵠ
    return z * scale, 1.0 if vouched else 0.0
