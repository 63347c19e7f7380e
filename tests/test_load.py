"""Tests of extraction.load on CSV files: one test per validation case, plus round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from extraction.demonstration import DEMO_COLUMNS, Demonstration, save_demonstration_csv
from extraction.errors import InvalidInput
from extraction.load import LoadParams, load_demonstration

HEADER = ",".join(DEMO_COLUMNS)


def sample_demo(n: int = 50, rate: float = 100.0, extras: bool = False) -> Demonstration:
    """A smooth demonstration: a wiggle on a table at z = 0.72 m, sampled at ``rate`` [Hz]."""
    t = np.arange(n) / rate
    position = np.c_[0.5 + 0.1 * np.sin(t), -0.3 + 0.1 * np.cos(t), np.full(n, 0.72)]
    angle = 0.3 * np.sin(t)
    orientation = np.c_[np.zeros(n), np.zeros(n), np.sin(angle / 2), np.cos(angle / 2)]
    more = {"force": 5.0 + np.sin(t)} if extras else {}
    return Demonstration(t, position, orientation, extras=more)


def rows_of(demo: Demonstration) -> list[list[str]]:
    """The demonstration as CSV cells (header row first)."""
    cells = [list(DEMO_COLUMNS)]
    for i in range(len(demo)):
        values = [demo.t[i], *demo.position[i], *demo.orientation[i]]
        cells.append([f"{v:.9f}" for v in values])
    return cells


def write(tmp_path: Path, cells: list[list[str]], name: str = "demo.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(",".join(r) for r in cells) + "\n")
    return path


def refused(path: Path, row: int | None = None, field: str | None = None, **kw) -> InvalidInput:
    """Load ``path``, expect InvalidInput naming file, row and field on one line; return it."""
    with pytest.raises(InvalidInput) as info:
        load_demonstration(path, **kw)
    err = info.value
    message = str(err)
    assert "\n" not in message
    assert str(path) in message and err.source == str(path)
    assert err.row == row
    assert err.field == field
    if row is not None:
        assert f"row {row}" in message
    if field is not None:
        assert f"field '{field}'" in message
    return err


@pytest.fixture
def cells() -> list[list[str]]:
    return rows_of(sample_demo())


# ---------------------------------------------------------------- the file itself


def test_missing_file(tmp_path):
    err = refused(tmp_path / "nope.csv")
    assert "no such file" in str(err)


def test_unknown_kind_of_file(tmp_path):
    path = tmp_path / "demo.txt"
    path.write_text(HEADER + "\n")
    assert "expected a .csv file" in str(refused(path))


def test_folder_that_is_no_bag(tmp_path):
    assert "ROS 2 bag folder" in str(refused(tmp_path))


def test_binary_file(tmp_path):
    path = tmp_path / "demo.csv"
    path.write_bytes(HEADER.encode() + b"\n0,1,2\x00\x01\x02\n")
    assert "binary" in str(refused(path, row=2))


def test_not_utf8(tmp_path):
    path = tmp_path / "demo.csv"
    path.write_bytes(HEADER.encode() + b"\n\n0.0,0.5\xff,0,0,0,0,0,1\n")
    assert "not UTF-8" in str(refused(path, row=3))


@pytest.mark.parametrize("text", ["", "\n\n", "  \r\n"])
def test_empty_file(tmp_path, text):
    path = tmp_path / "demo.csv"
    path.write_text(text)
    assert "empty file" in str(refused(path, row=1))


# ------------------------------------------------------------------------ header


def test_header_only(tmp_path, cells):
    err = refused(write(tmp_path, cells[:1]), row=2)
    assert "0 data rows" in str(err) and "at least 10" in str(err)


def test_one_data_row(tmp_path, cells):
    assert "1 data row;" in str(refused(write(tmp_path, cells[:2]), row=2))


def test_min_samples_is_a_parameter(tmp_path, cells):
    path = write(tmp_path, cells[:10])  # 9 data rows
    refused(path, row=10)
    assert len(load_demonstration(path, params=LoadParams(min_samples=9))) == 9


def test_missing_column(tmp_path, cells):
    for row in cells:
        del row[7]
    err = refused(write(tmp_path, cells), row=1, field="qw")
    assert "missing column(s) qw" in str(err)


def test_duplicate_column(tmp_path, cells):
    for row in cells:
        row.append(row[1])
    err = refused(write(tmp_path, cells), row=1, field="x")
    assert "appears twice (columns 2 and 9)" in str(err)


def test_unnamed_column(tmp_path, cells):
    cells[0].append("")
    for row in cells[1:]:
        row.append("1.0")
    assert "column 9 of the header has no name" in str(refused(write(tmp_path, cells), row=1))


@pytest.mark.parametrize("sep", [";", "\t"])
def test_not_comma_separated(tmp_path, cells, sep):
    path = tmp_path / "demo.csv"
    path.write_text("\n".join(sep.join(r) for r in cells) + "\n")
    assert f"separated by commas, found {sep!r}" in str(refused(path, row=1))


def test_no_header(tmp_path, cells):
    err = refused(write(tmp_path, cells[1:]), row=1)
    assert "numbers, not column names" in str(err)


def test_any_column_order(tmp_path, cells):
    order = [3, 0, 7, 1, 5, 2, 6, 4]
    shuffled = [[row[k] for k in order] for row in cells]
    a = load_demonstration(write(tmp_path, cells, "a.csv"))
    b = load_demonstration(write(tmp_path, shuffled, "b.csv"))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.orientation, b.orientation)


def test_header_whitespace_bom_and_crlf(tmp_path, cells):
    path = tmp_path / "demo.csv"
    text = "\r\n".join(", ".join(r) for r in cells) + "\r\n"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert len(load_demonstration(path)) == len(cells) - 1


# -------------------------------------------------------------------------- rows


def test_row_with_too_few_values(tmp_path, cells):
    del cells[5][6:]
    err = refused(write(tmp_path, cells), row=6, field="qz")
    assert "6 values, but the header names 8 columns" in str(err)


def test_row_with_too_many_values(tmp_path, cells):
    cells[5].append("3.0")
    assert "9 values" in str(refused(write(tmp_path, cells), row=6))


def test_blank_lines_keep_row_numbers(tmp_path, cells):
    cells.insert(3, [""])
    cells[8][2] = "oops"
    refused(write(tmp_path, cells), row=9, field="y")


def test_non_numeric_value(tmp_path, cells):
    cells[4][3] = "0.72m"
    assert "'0.72m' is not a number" in str(refused(write(tmp_path, cells), row=5, field="z"))


def test_a_digit_separator_is_not_a_number(tmp_path, cells):
    """Python's float reads '0_72' as 72: a typo a CSV does not mean."""
    cells[4][3] = "0_72"
    assert "'0_72' is not a number" in str(refused(write(tmp_path, cells), row=5, field="z"))


def test_empty_value(tmp_path, cells):
    cells[7][0] = " "
    assert "empty value" in str(refused(write(tmp_path, cells), row=8, field="t"))


@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-Infinity", "1e999"])
def test_not_finite(tmp_path, cells, value):
    cells[12][2] = value
    assert "not a finite number" in str(refused(write(tmp_path, cells), row=13, field="y"))


# -------------------------------------------------------------------------- time


def test_duplicate_time(tmp_path, cells):
    cells[20][0] = cells[19][0]
    err = refused(write(tmp_path, cells), row=21, field="t")
    assert "repeats" in str(err) and "strictly increasing" in str(err)


def test_decreasing_time(tmp_path, cells):
    cells[20][0] = "0.05"
    err = refused(write(tmp_path, cells), row=21, field="t")
    assert "time 0.05 is before the previous sample's 0.18" in str(err)


@pytest.mark.parametrize(
    ("scale", "rate", "unit"),
    [
        (1e3, 100.0, "milliseconds"),
        (1e9, 100.0, "nanoseconds"),
        (1e3, 1000.0, "milliseconds"),
        (1e6, 1000.0, "microseconds"),  # a step of 1000: not milliseconds (1 Hz)
        (1e9, 1000.0, "nanoseconds"),
        (1e6, 5000.0, "microseconds"),  # not milliseconds at 5 Hz
        (1e9, 10000.0, "nanoseconds"),  # not microseconds at 10 Hz
    ],
)
def test_time_in_wrong_unit(tmp_path, scale, rate, unit):
    """The unit guessed is the one giving the most usual rate, which the error states;
    a median step over 1 s names the first step's row, a duration the last row."""
    demo = sample_demo(n=4000, rate=rate)
    cells = rows_of(demo)
    for row, t in zip(cells[1:], demo.t, strict=True):
        row[0] = f"{t * scale:.3f}"
    step_too_long = scale / rate > LoadParams().max_plausible_sample_interval
    err = refused(write(tmp_path, cells), row=3 if step_too_long else len(cells), field="t")
    assert f"timestamps look like {unit} (then sampled at {rate:.4g} Hz); give seconds" in str(err)


# ---------------------------------------------------------------- quaternion


@pytest.mark.parametrize("q", [("0", "0", "0", "0.9"), ("0", "0", "0", "0")])
def test_quaternion_not_unit(tmp_path, cells, q):
    cells[30][4:8] = q
    err = refused(write(tmp_path, cells), row=31, field="qx,qy,qz,qw")
    assert "quaternion norm" in str(err) and "tolerance 0.001" in str(err)


def test_nearly_unit_quaternion_is_normalized(tmp_path, cells):
    cells[30][4:8] = ["0", "0", "0", "1.0004"]
    demo = load_demonstration(write(tmp_path, cells))
    np.testing.assert_allclose(np.linalg.norm(demo.orientation, axis=1), 1.0, atol=1e-15)
    np.testing.assert_array_equal(demo.orientation[29], [0, 0, 0, 1])


# ----------------------------------------------------------------- positions


def test_positions_in_millimetres(tmp_path):
    demo = sample_demo()
    cells = rows_of(demo)
    for row, p in zip(cells[1:], demo.position, strict=True):
        row[1:4] = [f"{v * 1000:.3f}" for v in p]
    err = refused(write(tmp_path, cells), row=2, field="z")
    assert "positions look like millimetres" in str(err)
    assert "(max |z| = 720, over 10 m); give metres" in str(err)


def test_positions_span_too_far(tmp_path, cells):
    for k, row in enumerate(cells[1:]):
        row[1] = f"{-6.0 + 0.25 * k:.3f}"  # -6 m .. +6.25 m: each within 10 m, 12 m span
    err = refused(write(tmp_path, cells), row=len(cells), field="x")
    assert "x spans 12.25" in str(err) and "millimetres" in str(err)


# ---------------------------------------------------------------- extras, I/O


def test_extras_kept(tmp_path):
    demo = sample_demo(extras=True)
    path = tmp_path / "demo.csv"
    save_demonstration_csv(demo, path)
    loaded = load_demonstration(path)
    assert list(loaded.extras) == ["force"]
    np.testing.assert_allclose(loaded.extras["force"], demo.extras["force"], atol=1e-6)
    assert not loaded.extras["force"].flags.writeable


def test_non_numeric_extra(tmp_path, cells):
    cells[0].append("label")
    for row in cells[1:]:
        row.append("1")
    cells[9][8] = "wipe"
    refused(write(tmp_path, cells), row=10, field="label")


def test_nan_in_extra(tmp_path, cells):
    cells[0].append("force")
    for row in cells[1:]:
        row.append("2.5")
    cells[9][8] = "nan"
    refused(write(tmp_path, cells), row=10, field="force")


def test_round_trip(tmp_path):
    """save -> load keeps the data; load -> save -> load -> save is byte-stable."""
    demo = sample_demo(n=300, extras=True)
    paths = [tmp_path / f"{k}.csv" for k in range(3)]
    save_demonstration_csv(demo, paths[0])
    loaded = load_demonstration(paths[0])
    assert loaded.source == str(paths[0])
    np.testing.assert_allclose(loaded.t, demo.t, atol=1e-6)
    np.testing.assert_allclose(loaded.position, demo.position, atol=1e-9)
    np.testing.assert_allclose(loaded.orientation, demo.orientation, atol=1e-8)
    np.testing.assert_allclose(loaded.extras["force"], demo.extras["force"], atol=1e-6)
    save_demonstration_csv(loaded, paths[1])
    save_demonstration_csv(load_demonstration(paths[1]), paths[2])
    assert paths[1].read_bytes() == paths[2].read_bytes()


def test_six_thousand_rows(tmp_path):
    """A 60 s demonstration at 100 Hz (6000 rows) loads whole (its speed is a row of
    scripts/bench.py)."""
    path = tmp_path / "demo.csv"
    save_demonstration_csv(sample_demo(n=6000, extras=True), path)
    demo = load_demonstration(path)
    assert len(demo) == 6000


def test_leading_blank_lines_shift_the_header(tmp_path, cells):
    del cells[0][7]
    path = tmp_path / "demo.csv"
    path.write_text("\n\n" + "\n".join(",".join(r) for r in cells) + "\n")
    refused(path, row=3, field="qw")


def test_comment_lines_are_skipped_and_rows_keep_their_numbers(tmp_path, cells):
    """A logger's '# ...' preamble (before: 'columns must be separated by commas, found
    ' ''), and a comment between rows: skipped; errors still name the file's rows."""
    path = tmp_path / "demo.csv"
    body = [",".join(r) for r in cells]
    body.insert(4, "# paused")
    path.write_text("# logged by my_node\n# units: m\n" + "\n".join(body) + "\n")
    assert len(load_demonstration(path)) == len(cells) - 1
    cells[8][2] = "oops"
    body = [",".join(r) for r in cells]
    body.insert(4, "  # paused")
    path.write_text("# logged by my_node\n" + "\n".join(body) + "\n")
    refused(path, row=11, field="y")  # file row: 1 comment, the header, 3 rows, 1 comment


def test_a_commented_header_is_the_header(tmp_path, cells):
    """numpy.savetxt(header=...) writes '# t,x,y,...': that comment is the header."""
    path = tmp_path / "demo.csv"
    text = "\n".join(",".join(r) for r in cells)
    path.write_text("# recorded 2026-12-18\n# " + text + "\n")
    assert len(load_demonstration(path)) == len(cells) - 1
    path.write_text("# " + text.replace(",qw", "", 1) + "\n")  # not every column named
    assert "header" in str(refused(path, row=2))


def test_quoted_and_upper_case_columns(tmp_path, cells):
    """A quote-all CSV writer's file ("t","x",... and "0.25") and upper-case names load
    as the plain file does."""
    plain_demo = load_demonstration(write(tmp_path, cells))
    quoted = [[f'"{c}"' for c in row] for row in cells]
    quoted[0] = [f'"{c.upper()}"' for c in cells[0]]
    demo = load_demonstration(write(tmp_path, quoted))
    np.testing.assert_array_equal(demo.position, plain_demo.position)
    np.testing.assert_array_equal(demo.t, plain_demo.t)
    upper = [row[:] for row in cells]
    upper[0] = [c.upper() for c in cells[0]]
    np.testing.assert_array_equal(load_demonstration(write(tmp_path, upper)).t, plain_demo.t)


def test_a_column_in_another_case_beside_its_own_is_an_extra(tmp_path, cells):
    """t and T (a temperature, say): T is an extra column, not a second t; a stray quote
    in a cell is not dropped silently."""
    with_t = [
        row + [cell] for row, cell in zip(cells, ["T"] + ["21.5"] * (len(cells) - 1), strict=True)
    ]
    demo = load_demonstration(write(tmp_path, with_t))
    assert demo.extras["T"][0] == 21.5
    stray = [row[:] for row in cells]
    stray[6][7] = stray[6][7] + '"'
    refused(write(tmp_path, stray, "stray.csv"), row=7, field="qw")
