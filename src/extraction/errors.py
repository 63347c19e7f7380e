"""The one exception hierarchy of :mod:`extraction`.

Every exception carries the data a user needs to act on it, and an ``exit_code``
that the command-line interface maps to (see ``docs/formats.md``):

* :class:`InvalidInput` (exit 2): the file, row or field is malformed.
* :class:`DemonstrationRejected` (exit 3): the input is well formed, but the
  paper's assumptions do not hold; ``reason`` says what to do instead.
"""

from __future__ import annotations


class ExtractionError(Exception):
    """Base class of every error raised by :mod:`extraction`."""

    exit_code: int = 1


class InvalidInput(ExtractionError):
    """Malformed input: a missing file, a wrong column, NaN, bad YAML...

    Attributes:
        message: what is wrong, without the file, row and field.
        source: the file (or other input) that is wrong, or ``None``.
        row: 1-based row number in the file (header is row 1), or ``None``.
        field: the column or key that is wrong, or ``None``.
    """

    exit_code = 2

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        row: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.row = row
        self.field = field
        where = []
        if source is not None:
            where.append(str(source))
        if row is not None:
            where.append(f"row {row}")
        if field is not None:
            where.append(f"field '{field}'")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class DemonstrationRejected(ExtractionError):
    """The demonstration does not meet the method's assumptions.

    Attributes:
        reason: a short machine-friendly tag (for example ``"no_lift"``).
        message: what failed, without the advice.
        advice: what the user should do instead, in one sentence.
    """

    exit_code = 3

    def __init__(self, reason: str, message: str, *, advice: str = "") -> None:
        self.reason = reason
        self.message = message
        self.advice = advice
        super().__init__(f"{message}: {advice}" if advice else message)
