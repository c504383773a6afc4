"""Numbers and lists as the book's sentences print them, for myst-nb ``glue``.

A chapter computes a value and glues it; ``{glue:text}`name``` then prints it in a sentence.  Most values
are glued as numbers and formatted by the role (``{glue:text}`name:.2f```); the helpers here make the few
texts a format specification cannot: powers of ten as they are typeset (``10⁻⁵``), lists of pairs and
words joined with "and".
"""

import math

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def power_of_ten(value, digits=1):
    """``value`` written with a power of ten: ``10⁻⁵`` for 1e-5, ``3.2 × 10⁻⁵`` for 3.2e-5.

    Parameters
    ----------
    value : float
        A positive number.
    digits : int
        Decimals of the mantissa when ``value`` is not a power of ten.

    Returns
    -------
    str
        The number as the book's prose prints tolerances and small errors.
    """
    if not value > 0 or not math.isfinite(value):
        raise ValueError(f"value must be positive and finite, got {value!r}")
    exponent = math.floor(math.log10(value))
    mantissa = value / 10.0**exponent
    if round(mantissa, digits) >= 10.0:
        exponent, mantissa = exponent + 1, mantissa / 10.0
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    if math.isclose(mantissa, 1.0, rel_tol=1e-9):
        return power
    return f"{mantissa:.{digits}f} × {power}"


def words(items, conjunction="and"):
    """``a``, ``a and b``, ``a, b and c``: items (converted with ``str``) joined as in a sentence."""
    items = [str(item) for item in items]
    if len(items) <= 1:
        return "".join(items)
    return f"{', '.join(items[:-1])} {conjunction} {items[-1]}"


def pairs(points):
    """Points (L̃′₀, T̃₀) as the text writes them: ``(2, 1.1) and (2, 1.4)`` (``%g`` for each number)."""
    return words(f"({a:g}, {b:g})" for a, b in points)
