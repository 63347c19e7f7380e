"""Read a demonstration CSV file: text, header ``t,x,y,z,qx,qy,qz,qw`` in any order, cells.

Rows in messages are 1-based file lines (the header is row 1). Blank lines are
skipped; extra numeric columns are kept as ``Demonstration.extras``. The samples
are then validated by :func:`extraction.load_validation.checked_demonstration`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .demonstration import DEMO_COLUMNS, Demonstration
from .errors import InvalidInput
from .load_validation import checked_demonstration, plural, printable
from .params import LoadParams

__all__ = ["read_csv"]


def _read_text(path: Path) -> str:
    """The file as text, or InvalidInput naming why it is not a text file."""
    source = str(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InvalidInput(f"cannot read: {err.strerror or err}", source=source) from None
    nul = data.find(b"\x00")
    if nul >= 0:
        row = data.count(b"\n", 0, nul) + 1
        raise InvalidInput(
            f"binary data (NUL byte at offset {nul}); expected CSV text", source=source, row=row
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        row = data.count(b"\n", 0, err.start) + 1
        raise InvalidInput(
            f"not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start}); "
            "expected CSV text",
            source=source,
            row=row,
        ) from None


def _parse_header(cells: list[str], source: str, row: int) -> dict[str, int]:
    """Column name -> column index, after checking names are present and unique."""
    expected = ",".join(DEMO_COLUMNS)
    if not any(c in DEMO_COLUMNS for c in cells) and all(_is_number(c) for c in cells):
        raise InvalidInput(
            f"the first row holds numbers, not column names; add the header '{expected}'",
            source=source,
            row=row,
        )
    index: dict[str, int] = {}
    for k, name in enumerate(cells):
        if not name:
            raise InvalidInput(
                f"column {k + 1} of the header has no name (stray comma?)", source=source, row=row
            )
        if name in index:
            raise InvalidInput(
                f"column '{name}' appears twice (columns {index[name] + 1} and {k + 1})",
                source=source,
                row=row,
                field=name,
            )
        index[name] = k
    missing = [c for c in DEMO_COLUMNS if c not in index]
    if missing:
        raise InvalidInput(
            f"missing column(s) {', '.join(missing)}; the header must name {expected} "
            f"(any order), got '{','.join(cells)}'",
            source=source,
            row=row,
            field=missing[0],
        )
    return index


#: A whole cell in double quotes (spaces around allowed), as a quote-all writer writes it.
_QUOTED = re.compile(r'(?<![^,])\s*"([^",]*)"\s*(?![^,])')


def _column_names(cells: list[str]) -> list[str]:
    """The header cells as column names, without the double quotes a quote-all CSV
    writer puts around them. A name that is one of :data:`DEMO_COLUMNS` in another case
    (``T``, ``QW``) is that column, unless the header has that column too (``t`` and ``T``:
    ``T`` is then an extra column of its own)."""
    names = []
    for cell in cells:
        name = cell.strip()
        if len(name) >= 2 and name[0] == name[-1] == '"':
            name = name[1:-1].strip()
        names.append(printable(name))
    exact = set(names)
    return [n.lower() if n.lower() in DEMO_COLUMNS and n.lower() not in exact else n for n in names]


def _is_number(cell: str) -> bool:
    """A decimal number as a CSV writes it (Python's float also takes '0_4' for 4: not here)."""
    if "_" in cell:
        return False
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _names_the_columns(line: str) -> bool:
    """True when a comma-separated ``line`` names every column of :data:`DEMO_COLUMNS`."""
    names = {cell.strip().lower() for cell in line.split(",")}
    return set(DEMO_COLUMNS) <= names


def read_csv(path: Path, params: LoadParams) -> Demonstration:
    source = str(path)
    text = _read_text(path)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    # (file row, line) of every line that is neither blank nor a comment ('#' first, as a
    # logger's preamble); file rows are 1-based, so errors still name the file's own rows.
    # A comment before the data that names the columns is the header ('# t,x,y,...', as
    # numpy.savetxt writes it).
    numbered = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        if line.lstrip().startswith("#"):
            if not numbered and _names_the_columns(line.lstrip().lstrip("#")):
                numbered.append((i + 1, line.lstrip().lstrip("#")))
            continue
        numbered.append((i + 1, line))
    if not numbered:
        raise InvalidInput(
            f"empty file; expected the header '{','.join(DEMO_COLUMNS)}' and at least "
            f"{params.min_samples} rows",
            source=source,
            row=1,
        )
    header_row, header_line = numbered[0]
    if "," not in header_line:
        other = next((sep for sep in (";", "\t", " ") if sep in header_line.strip()), None)
        if other is not None:
            raise InvalidInput(
                f"columns must be separated by commas, found {other!r}; "
                f"the header must be '{','.join(DEMO_COLUMNS)}'",
                source=source,
                row=header_row,
            )
    names = _column_names(header_line.split(","))
    index = _parse_header(names, source, header_row)
    body = numbered[1:]
    ncols = len(names)
    for row, line in body:
        count = line.count(",") + 1
        if count != ncols:
            field = names[count] if count < ncols else None
            raise InvalidInput(
                f"{count} values, but the header names {ncols} columns ({','.join(names)})",
                source=source,
                row=row,
                field=field,
            )
    rows = np.array([r for r, _ in body], dtype=int)
    if len(body) < params.min_samples:
        raise InvalidInput(
            f"{plural(len(body), 'data row')}; a demonstration needs at least {params.min_samples}",
            source=source,
            row=int(rows[-1]) if len(body) else header_row + 1,
        )
    joined = ",".join(line for _, line in body)
    if '"' in joined:  # a quote-all writer's "0.25": the quotes are not part of the number
        body = [(row, _QUOTED.sub(r"\1", line)) for row, line in body]
        joined = ",".join(line for _, line in body)  # a stray quote stays: not a number
    try:
        if "_" in joined:  # a digit separator numpy's float would take: not a CSV number
            raise ValueError
        table = np.array(joined.split(","), dtype=float).reshape(len(body), ncols)
    except ValueError:
        _raise_first_non_number(body, names, source)
        raise  # unreachable: the row-by-row pass finds the cell numpy refused
    return checked_demonstration(
        table[:, [index[c] for c in DEMO_COLUMNS]],
        {n: table[:, k] for n, k in index.items() if n not in DEMO_COLUMNS},
        source=source,
        row_of=lambda i: int(rows[i]),
        fields=DEMO_COLUMNS,
        params=params,
    )


def _raise_first_non_number(body: list[tuple[int, str]], names: list[str], source: str) -> None:
    """Raise InvalidInput naming the first cell that is not a number."""
    for row, line in body:
        for name, cell in zip(names, line.split(","), strict=True):
            if not _is_number(cell):
                shown = cell.strip()
                what = "empty value" if not shown else f"'{printable(shown[:40])}' is not a number"
                raise InvalidInput(what, source=source, row=row, field=name)
