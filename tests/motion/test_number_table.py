import io
import itertools

import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion import number_table
from humotion.motion.number_table import read_table


def _read(text: str, cols=3, rows=None, **kw):
    data = text.encode()
    lines = [ln for ln in text.splitlines() if ln.split()]
    return read_table(io.BytesIO(data), cols, len(lines) if rows is None else rows, first_line=10, size=len(data),
                      source="t.bvh", what="frame", **kw)


@pytest.mark.parametrize("block", [1 << 20, 7, 64])
def test_values_are_what_float_reads_bit_for_bit_across_blocks(monkeypatch, block):
    monkeypatch.setattr(number_table, "BLOCK_BYTES", block)
    rng = np.random.default_rng(1)
    v = rng.normal(size=(50, 6)) * 10.0 ** rng.integers(-8, 8, size=(50, 6))
    rows = [" ".join(f"{x:.6g}" if i % 2 else repr(float(x)) for i, x in enumerate(r)) for r in v]
    text = "\n".join(rows) + "\n"
    got = _read(text, cols=6)
    want = np.array([[float(t) for t in r.split()] for r in rows])
    assert got.shape == (50, 6) and np.array_equal(got, want)


def test_blank_lines_tabs_crlf_and_old_mac_line_ends():
    want = np.array([[1, 2, 3], [4, 5, 6]], float)
    for text in ("1 2 3\n\n  \n4 5 6\n", "1\t2  3 \r\n4 5\t6\r\n", "1 2 3\r4 5 6\r", "1 2 3\n4 5 6", "+1 2. 3e0\n4 5 .6e1\n",
                 "1_0 2 3\n4 5 6\n"):
        got = _read(text)
        assert np.array_equal(got, want if "1_0" not in text else [[10, 2, 3], [4, 5, 6]]), text


@pytest.mark.parametrize(
    "text, line, words",
    [
        ("1 2 3\n4 5\n", 11, "expected 3 values per frame, got 2"),
        ("1 2 3 4\n5 6\n", 10, "got 4"),  # the totals agree, the rows do not
        ("1 2 3\n4 x 6\n", 11, "non-number"),
        ("1 2 3\n\n4 1e 6\n", 12, "non-number"),
        ("1 2 3\n4 nan 6\n", 11, "NaN or infinity"),
        ("1 2 3\n4 inf 6\n", 11, "NaN or infinity"),
        ("1 2 3\n4 1e305 6\n", 11, "beyond"),
    ],
)
def test_errors_name_the_line(text, line, words):
    with pytest.raises(InputError, match=words) as e:
        _read(text, rows=5, max_abs=1e6)
    assert e.value.path == "t.bvh" and e.value.line == line


def test_more_rows_than_stated_names_the_first_extra_line():
    with pytest.raises(InputError, match="more frame lines follow than the 2 stated") as e:
        _read("1 2 3\n4 5 6\n\n7 8 9\n", rows=2)
    assert e.value.line == 13


def test_fewer_rows_are_returned_for_the_caller_to_judge():
    assert _read("1 2 3\n", rows=4).shape == (1, 3)


def test_the_allocation_is_bounded_by_the_bytes_not_the_stated_rows():
    data = b"1 2 3\n"
    out = read_table(io.BytesIO(data), 3, 10**9, first_line=1, size=len(data))
    assert out.shape == (1, 3) and out.base is not None and out.base.nbytes < 1000


def test_a_line_without_an_end_beyond_the_limit_is_refused(monkeypatch):
    monkeypatch.setattr(number_table, "BLOCK_BYTES", 1024)
    with pytest.raises(InputError, match="longer than"):
        _read("1 " * 20000, rows=1)


def test_line_starts_cut_just_after_newlines_and_cover_the_range():
    data = b"".join(b"%d %d %d\n" % (k, k + 1, k + 2) for k in range(2000))
    f = io.BytesIO(b"head\n" + data)
    cuts = number_table.line_starts(f, 5, 5 + len(data), 1000, 64, first_step=100)
    assert cuts[0] == 5 and cuts[-1] == 5 + len(data) and cuts == sorted(set(cuts))
    assert 100 <= cuts[1] - 5 < 120 and all(f.getvalue()[c - 1:c] == b"\n" for c in cuts[1:-1])
    parts = [_read_part(f, a, b) for a, b in itertools.pairwise(cuts)]
    assert np.array_equal(np.concatenate([p for p, _ in parts]), np.array([[k, k + 1, k + 2] for k in range(2000)]))
    assert sum(n for _, n in parts) == 2000


def test_line_starts_without_a_newline_in_reach_is_none():
    f = io.BytesIO(b"1 2 3\r" * 1000)
    assert number_table.line_starts(f, 0, 6000, 1000, 64) is None


def test_read_table_lines_counts_blank_lines_and_a_byte_range_ends_at_its_stop():
    f = io.BytesIO(b"skip\n1 2 3\n\n  \n4 5 6\n7 8 9\n")
    values, lines = _read_part(f, 5, 21)
    assert np.array_equal(values, [[1, 2, 3], [4, 5, 6]]) and lines == 4


def _read_part(f, start, stop):
    return number_table.read_table_lines(number_table.ByteRange(f, start, stop), 3, 10**6, first_line=1,
                                         size=stop - start)
