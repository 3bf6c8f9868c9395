"""Bulk parsing of a text table of numbers: the MOTION section of a BVH file.

:func:`read_table` reads rows of whitespace-separated numbers from a binary stream in blocks
of about a megabyte into one preallocated float64 array, each block by numpy's C reader
(``np.loadtxt`` over its lines), so no Python object outlives its block and the file is never
held whole, as text or as lines. A block numpy's reader does not take as it is (a value
``float()`` reads but it does not, a row of another length, a wild value) goes through the
exact path: each line split and each value read as ``float()`` reads it, bit for bit. A
200 MB BVH: ``benchmarks/bvh_load.py``; numpy's conversion of each number (correctly rounded,
as ``float()``) is most of the time: per megabyte here 19-24 ms, the same whether its lines are
handed over as bytes or as text, split at any whitespace or at single spaces, while the
line-by-line parser this replaced took ~67 ms for the whole file. Every error names the line: a row with another number
of values, a non-number, NaN or infinity, a value beyond ``max_abs``, more rows than stated.

For worker processes (``humotion.motion.bvh``): :func:`line_starts` cuts a file's table into
parts at line starts, :class:`ByteRange` hands one part to :func:`read_table_lines`, which also
counts its lines so that the parts' errors can be put on their lines in the file.
"""

from __future__ import annotations

import warnings

import numpy as np

from humotion.errors import InputError

BLOCK_BYTES = 1 << 20


def read_table(stream, cols: int, rows: int, *, first_line: int, size: int, source=None, what: str = "row",
               max_abs: float | None = None) -> np.ndarray:
    """Read at most ``rows`` rows of ``cols`` numbers, one row per non-blank line; the array
    of :func:`read_table_lines` (same arguments)."""
    return read_table_lines(stream, cols, rows, first_line=first_line, size=size, source=source, what=what,
                            max_abs=max_abs)[0]


def read_table_lines(stream, cols: int, rows: int, *, first_line: int, size: int, source=None, what: str = "row",
                     max_abs: float | None = None) -> tuple[np.ndarray, int]:
    """Read at most ``rows`` rows of ``cols`` numbers, one row per non-blank line, and count the lines.

    Args:
        stream: binary stream positioned at the first row; read to its end.
        cols: numbers per row (>= 1).
        rows: rows the header states; one more non-blank line is an error.
        first_line: 1-based line number of the stream's first line (for errors).
        size: bytes left in the stream (bounds the allocation, whatever ``rows`` says).
        source: the file, for errors.
        what: the name of a row in messages ("frame").
        max_abs: largest magnitude admitted, None for any finite value.
    Returns:
        ((n, cols) float64, n <= rows (fewer when the stream ends early: the caller decides);
        the lines read, blank ones included).
    Raises:
        InputError naming ``source`` and the line.
    """
    out = np.empty((min(rows, row_bound(size, cols)), cols))
    n, line, tail = 0, first_line, b""
    max_line = max_line_bytes(cols)
    while True:
        block = stream.read(BLOCK_BYTES)
        data = tail + block
        if block:
            cut = data.rfind(b"\n") + 1 or data.rfind(b"\r") + 1
            if not cut:
                if len(data) > max_line:
                    raise InputError(f"a {what} line is longer than {max_line} bytes", path=source, line=line)
                tail = data
                continue
            data, tail = data[:cut], data[cut:]
        if data:
            values, row_lines, lines = _parse_block(data, cols, line, source, what, max_abs)
            if n + len(values) > rows:
                row_lines = row_lines or row_lines_of(data.split(b"\n"), line)
                raise InputError(f"more {what} lines follow than the {rows} stated", path=source,
                                 line=row_lines[rows - n])
            out[n:n + len(values)] = values
            n += len(values)
            line += lines
        if not block:
            return out[:n], line - first_line


class ByteRange:
    """The bytes ``[start, stop)`` of a binary file as a stream for :func:`read_table` (only
    ``read``): a worker process reads its part of the MOTION section without the rest."""

    def __init__(self, f, start: int, stop: int):
        self.f, self.left = f, stop - start
        f.seek(start)

    def read(self, n: int) -> bytes:
        data = self.f.read(min(n, self.left))
        self.left -= len(data)
        return data


def line_starts(f, start: int, stop: int, step: int, max_line: int, first_step: int | None = None) -> list[int] | None:
    """Offsets ``[start, ..., stop]`` of ``f`` about ``step`` bytes apart (the first
    ``first_step``), each (but the ends) just after a newline; None where ``max_line`` bytes
    after a cut hold no newline (old Mac line ends, or a line too long: the serial reader says which)."""
    cuts = [start]
    gap = first_step or step
    while cuts[-1] + gap < stop:
        f.seek(cuts[-1] + gap)
        at = f.read(max_line).find(b"\n")
        if at < 0:
            return None
        cut = cuts[-1] + gap + at + 1
        gap = step
        if cut >= stop:
            break
        cuts.append(cut)
    return cuts + [stop]


def row_bound(size: int, cols: int) -> int:
    """Most rows of ``cols`` numbers ``size`` bytes can hold (a number takes at least 2 bytes)."""
    return (size + 1) // (2 * cols) + 1


def max_line_bytes(cols: int) -> int:
    """Longest row line of ``cols`` numbers admitted."""
    return 64 * cols + 4096


def _parse_block(data: bytes, cols: int, first_line: int, source, what: str, max_abs):
    """(values (k, cols), line of each row (k,) or None, lines in ``data``) of whole lines:
    numpy's C reader first, the exact per-line path (:func:`_parse_lines`) for whatever it
    does not take as it is, and to name the line of an error."""
    if b"\r" in data and b"\n" not in data:
        data = data.replace(b"\r", b"\n")  # old Mac line ends
    lines = data.split(b"\n")
    if not lines[-1]:
        lines.pop()  # the empty piece after the block's last newline
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data" for a blank block
            values = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2, encoding="latin1")
    except ValueError:
        values = None
    if values is not None and values.size == 0:
        values = np.empty((0, cols))
    if values is None or values.shape[1] != cols or not _all_tame(values, max_abs):
        values, row_lines = _parse_lines(lines, cols, first_line, source, what, max_abs)
        return values, row_lines, len(lines)
    return values, None, len(lines)


def _tame(values: np.ndarray, max_abs) -> np.ndarray:
    ok = np.isfinite(values)
    return ok if max_abs is None else ok & (np.abs(values) <= max_abs)


def _all_tame(values: np.ndarray, max_abs) -> bool:
    """:func:`_tame` of every value, in one pass without a mask (NaN fails the comparison)."""
    if max_abs is None or not values.size:
        return bool(np.isfinite(values).all())
    return bool(np.abs(values).max() <= max_abs)


def row_lines_of(data_lines: list[bytes], first_line: int) -> list[int]:
    """1-based line numbers of the non-blank lines."""
    return [first_line + k for k, line in enumerate(data_lines) if line.split()]


def _parse_lines(lines: list[bytes], cols: int, first_line: int, source, what: str, max_abs):
    """The exact path: each line split, each value as ``float()`` reads it; InputError naming
    the line of the first row of another length, non-number, NaN / infinity or wild value."""
    tokens: list[bytes] = []
    row_lines: list[int] = []
    for k, line in enumerate(lines):
        row = line.split()
        if not row:
            continue
        if len(row) != cols:
            raise InputError(f"expected {cols} values per {what}, got {len(row)}", path=source, line=first_line + k)
        tokens += row
        row_lines.append(first_line + k)
    try:
        values = np.array(tokens, dtype=np.float64)  # float() of each token, in C
    except ValueError:
        i = next(i for i, t in enumerate(tokens) if not _is_number(t))
        raise InputError(f"{what} has a non-number", path=source, line=row_lines[i // cols]) from None
    wild = ~_tame(values, max_abs)
    if wild.any():
        i = int(np.flatnonzero(wild)[0])
        reason = "a NaN or infinity" if not np.isfinite(values[i]) else f"a value beyond +-{max_abs:g}"
        raise InputError(f"{what} has {reason}", path=source, line=row_lines[i // cols])
    return values.reshape(-1, cols), row_lines


def _is_number(token: bytes) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True
