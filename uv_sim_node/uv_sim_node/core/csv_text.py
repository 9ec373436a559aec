"""Tables of floats as CSV text, each number as Python's ``f"{v:.9g}"`` writes it, compiled.

The batch CSV of a long run is millions of numbers; Python's formatter costs ~0.4 us each (an
1800 s run's 3 M numbers took most of the command's time). :func:`format_rows` writes the same
bytes from a numba loop: the 9 significant digits come from a few correctly rounded float
operations, ``a * 10**s`` (``10**s`` exact for ``|s| <= 22``), whose error (~1e-7 on a 9-digit
integer) is far below the distance to the rounding boundary for all but a few in 10^6 numbers;
those, and the numbers >= 1e31, are left to Python's formatter (which rounds the
exact binary value correctly, half to even). NaN is ``nan`` whatever its sign bit, as Python
writes it.

References:
    ISO C ``%g`` (precision P = 9: exponent style when the exponent X < -4 or X >= P, trailing
    zeros removed); Python's format specification mini-language (``g``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uv_sim_node.core.types import FloatArray

__all__ = ["format_rows"]

_WIDTH = 32  # bytes of one number's slot: "-1.23456789e-100" is 16, then 9 digits of scratch
_SCRATCH = 23
_BLOCK = 16384  # rows formatted at a time (16384 x columns x 32 bytes of slots)
_NAN = np.frombuffer(b"nan", dtype=np.uint8)
_INF = np.frombuffer(b"inf", dtype=np.uint8)
_POW10 = np.array([10.0**k for k in range(23)])  # exact: 10**k < 2**53 * 2**k for k <= 22


@njit(cache=True)
def _digits(a: float) -> tuple[int, int]:
    """(D, X): ``a`` (finite, > 0) is D * 10**(X - 8) rounded to 9 digits; D = -1: not sure.

    y = a * 10**(8 - X) by multiplications with exact powers of ten (1e22 as often as needed,
    then one of 1..1e22, or a division for the numbers >= 1e9): each rounds once, by at most
    2**-53 of y < 1e9, so after j of them y is within j * 1.2e-7 of the exact product, and a
    fraction farther than that from one half rounds as the exact one would.
    """
    x10 = math.floor(math.log10(a))
    for _ in range(3):  # log10 may be one off next to a power of ten
        s = 8 - x10
        if s < -22:
            return -1, 0
        y = a
        rounded = 1
        while s > 22:
            y *= 1e22
            s -= 22
            rounded += 1
        y = y * _POW10[s] if s >= 0 else y / _POW10[-s]
        margin = 2.5e-7 * rounded
        if y >= 1e9 - 0.5 + margin:
            x10 += 1
        elif y < 1e8 - margin:
            x10 -= 1
        else:
            break
    else:
        return -1, 0
    whole = math.floor(y)
    frac = y - whole
    if abs(frac - 0.5) <= margin or y >= 1e9 - 0.5 - margin or y < 1e8:
        return -1, 0  # a rounding boundary within the float error: Python decides
    d = int(whole) + (1 if frac > 0.5 else 0)
    return d, x10


@njit(cache=True)
def _put_int(buf: np.ndarray, at: int, value: int, width: int) -> int:
    """Write ``value`` (>= 0) with at least ``width`` digits at ``at``; returns the new end."""
    n = 1
    v = value
    while v >= 10:
        v //= 10
        n += 1
    n = max(n, width)
    for i in range(n - 1, -1, -1):
        buf[at + i] = 48 + value % 10
        value //= 10
    return at + n


@njit(cache=True)
def _format_one(x: float, buf: np.ndarray, at: int) -> int:
    """Write ``x`` as ``%.9g`` into the slot at ``at``; the new end, or -1 (for Python).

    ``buf`` is flat and indexed from ``at`` (a view per number would cost more than the
    number: numba counts references to every view).
    """
    scratch = at + _SCRATCH
    if math.isnan(x):
        for i in range(3):
            buf[at + i] = _NAN[i]
        return at + 3
    neg = math.copysign(1.0, x) < 0.0
    if neg:
        buf[at] = 45  # '-'
        at += 1
    a = abs(x)
    if math.isinf(a):
        for i in range(3):
            buf[at + i] = _INF[i]
        return at + 3
    if a == 0.0:
        buf[at] = 48
        return at + 1
    d, x10 = _digits(a)
    if d < 0:
        return -1
    # The 9 digits in the slot's scratch (read before anything is written over them).
    for i in range(8, -1, -1):
        buf[scratch + i] = 48 + d % 10
        d //= 10
    last = 8
    while last > 0 and buf[scratch + last] == 48:
        last -= 1  # trailing zeros go
    if -4 <= x10 < 9:
        if x10 < 0:
            buf[at] = 48
            buf[at + 1] = 46  # '0.'
            at += 2
            for _ in range(-x10 - 1):
                buf[at] = 48
                at += 1
            for i in range(last + 1):
                buf[at] = buf[scratch + i]
                at += 1
            return at
        for i in range(x10 + 1):
            buf[at] = buf[scratch + i]
            at += 1
        if last > x10:
            buf[at] = 46
            at += 1
            for i in range(x10 + 1, last + 1):
                buf[at] = buf[scratch + i]
                at += 1
        return at
    buf[at] = buf[scratch]
    at += 1
    if last > 0:
        buf[at] = 46
        at += 1
        for i in range(1, last + 1):
            buf[at] = buf[scratch + i]
            at += 1
    buf[at] = 101  # 'e'
    buf[at + 1] = 45 if x10 < 0 else 43
    return _put_int(buf, at + 2, abs(x10), 2)


@njit(cache=True)
def _slots(table: FloatArray, slots: np.ndarray, length: np.ndarray) -> int:
    """Every number into its slot; returns the count of those left to Python.

    ``slots`` is flat, _WIDTH bytes a number, row-major; a length of -1 marks a number for
    Python.
    """
    left = 0
    at = 0
    for r in range(table.shape[0]):
        for c in range(table.shape[1]):
            end = _format_one(table[r, c], slots, at)
            length[r, c] = end - at if end >= 0 else -1
            if end < 0:
                left += 1
            at += _WIDTH
    return left


@njit(cache=True)
def _join(slots: np.ndarray, length: np.ndarray, out: np.ndarray) -> int:
    """The slots as CSV rows (comma between, CR LF after each, as ``csv.writer``) into ``out``."""
    at = 0
    base = 0
    for r in range(length.shape[0]):
        for c in range(length.shape[1]):
            if c:
                out[at] = 44
                at += 1
            for i in range(length[r, c]):
                out[at] = slots[base + i]
                at += 1
            base += _WIDTH
        out[at] = 13
        out[at + 1] = 10
        at += 2
    return at


def format_rows(table: FloatArray) -> bytes:
    """The rows of ``table`` (n, k) as CSV text: ``f"{v:.9g}"`` joined by ``,``, CR LF ends.

    The bytes ``csv.writer`` writes for ``[[f"{v:.9g}" for v in row] for row in table]``.
    """
    table = np.ascontiguousarray(table, dtype=np.float64)
    if table.ndim != 2:
        raise ValueError(f"table must be 2-D, got shape {table.shape}")
    parts = []
    for start in range(0, table.shape[0], _BLOCK):
        block = table[start : start + _BLOCK]
        slots = np.empty(block.size * _WIDTH, dtype=np.uint8)
        length = np.empty(block.shape, dtype=np.int64)
        if _slots(block, slots, length):
            for r, c in zip(*np.nonzero(length < 0), strict=True):
                text = f"{block[r, c]:.9g}".encode("ascii")
                at = (int(r) * block.shape[1] + int(c)) * _WIDTH
                slots[at : at + len(text)] = np.frombuffer(text, dtype=np.uint8)
                length[r, c] = len(text)
        out = np.empty(int(length.sum()) + block.shape[0] * (block.shape[1] + 1), dtype=np.uint8)
        parts.append(out[: _join(slots, length, out)].tobytes())
    return b"".join(parts)
