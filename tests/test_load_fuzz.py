"""Fuzz of the CSV loader: malformed files give InvalidInput (or a valid demonstration), never
another exception. 200 examples in all, derandomized so every run tries the same files."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from extraction.demonstration import DEMO_COLUMNS, Demonstration
from extraction.errors import InvalidInput
from extraction.load import DEFAULT_LOAD_PARAMS, load_demonstration

#: Multiplies every example count: CLEANPLAN_FUZZ_SCALE=50 pytest tests/test_load_fuzz.py
SCALE = int(os.environ.get("CLEANPLAN_FUZZ_SCALE", "1"))

FUZZ = settings(
    deadline=None,
    database=None,
    derandomize=True,  # same examples on every run
    suppress_health_check=[HealthCheck.too_slow],
)

N_ROWS = 14


def valid_cells(columns: list[str]) -> list[list[str]]:
    """A valid demonstration as CSV cells, header ``columns`` (a permutation, maybe extras)."""
    t = np.arange(N_ROWS) * 0.01
    angle = 0.2 * t
    values = {
        "t": t,
        "x": 0.5 + 0.1 * t,
        "y": -0.3 + 0.05 * t,
        "z": np.full(N_ROWS, 0.72),
        "qx": np.zeros(N_ROWS),
        "qy": np.zeros(N_ROWS),
        "qz": np.sin(angle / 2),
        "qw": np.cos(angle / 2),
    }
    table = [list(columns)]
    for i in range(N_ROWS):
        table.append([f"{values[c][i]:.9f}" if c in values else f"{i * 0.5:g}" for c in columns])
    return table


def text_of(cells: list[list[str]]) -> str:
    return "\n".join(",".join(row) for row in cells) + "\n"


def check_outcome(path, data: bytes) -> Demonstration | InvalidInput:
    """Load; a result must be valid, an error must be InvalidInput on one line naming the file."""
    path.write_bytes(data)
    try:
        demo = load_demonstration(path)
    except InvalidInput as err:
        message = str(err)
        assert len(message.splitlines()) == 1, message
        assert message.startswith(str(path))
        lines = data.count(b"\n") + data.count(b"\r") + 2
        assert err.row is None or 1 <= err.row <= lines
        return err
    n = len(demo)
    assert n >= DEFAULT_LOAD_PARAMS.min_samples
    assert np.isfinite(demo.t).all() and (np.diff(demo.t) > 0).all()
    assert np.isfinite(demo.position).all()
    assert np.abs(demo.position).max() <= DEFAULT_LOAD_PARAMS.max_plausible_coordinate
    np.testing.assert_allclose(np.linalg.norm(demo.orientation, axis=1), 1.0, atol=1e-12)
    assert all(v.shape == (n,) and np.isfinite(v).all() for v in demo.extras.values())
    return demo


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz") / "demo.csv"


@settings(FUZZ, max_examples=50 * SCALE)
@given(data=st.binary(max_size=400))
def test_random_bytes(target, data):
    check_outcome(target, data)


@settings(FUZZ, max_examples=50 * SCALE)
@given(
    order=st.permutations(DEMO_COLUMNS),
    extra=st.lists(st.sampled_from(["force", "t", "x", "qw", "", "ω", "a b"]), max_size=2),
    drop=st.one_of(st.none(), st.sampled_from(DEMO_COLUMNS)),
)
def test_header_permutations(target, order, extra, drop):
    columns = [c for c in order if c != drop] + extra
    outcome = check_outcome(target, text_of(valid_cells(columns)).encode())
    names = [c.strip() for c in columns]
    unique = all(names) and len(set(names)) == len(names)
    well_formed = unique and set(DEMO_COLUMNS) <= set(names)
    assert isinstance(outcome, Demonstration) == well_formed, outcome
    if isinstance(outcome, InvalidInput):
        assert outcome.row == 1


corrupt_value = st.one_of(
    st.text(max_size=8),
    st.sampled_from(["", "nan", "inf", "-inf", "1e999", "0x1", "1,2", "\n", "\r", "1e-320"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


@settings(FUZZ, max_examples=60 * SCALE)
@given(
    edits=st.lists(
        st.tuples(st.integers(0, N_ROWS), st.integers(0, 8), corrupt_value), min_size=1, max_size=3
    )
)
def test_cell_corruption(target, edits):
    cells = valid_cells([*DEMO_COLUMNS, "force"])
    for row, col, value in edits:
        cells[row][col] = value
    check_outcome(target, text_of(cells).encode("utf-8", errors="surrogatepass"))


@settings(FUZZ, max_examples=40 * SCALE)
@given(cut=st.floats(0.0, 1.0), crlf=st.booleans())
def test_truncation(target, cut, crlf):
    text = text_of(valid_cells(list(DEMO_COLUMNS)))
    if crlf:
        text = text.replace("\n", "\r\n")
    data = text.encode()
    outcome = check_outcome(target, data[: int(cut * len(data))])
    if isinstance(outcome, Demonstration):
        assert len(outcome) <= N_ROWS
