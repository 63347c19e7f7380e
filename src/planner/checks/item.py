"""One line of a check report: a measured value against a limit.

A check passes when its value is finite and stands in the stated ``relation`` to the
limit (``value <= limit`` by default). A check without a limit (``limit=None``) only
reports its value and passes whenever that value is finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The comparisons a check may state between its value and its limit.
RELATIONS = {
    "<=": lambda value, limit: value <= limit,
    ">=": lambda value, limit: value >= limit,
    ">": lambda value, limit: value > limit,
}


@dataclass(frozen=True)
class CheckItem:
    """The result of one check.

    Attributes:
        name: short identifier, e.g. ``"contact_distance"`` (``"s1.contact_distance"``
            for the second segment of a multi-segment plan).
        value: the measured worst case, in ``unit`` (NaN when it could not be measured).
        limit: the threshold, in ``unit``; ``None`` for a value that is only reported.
        passed: whether ``value <relation> limit`` holds (and the value is finite).
        detail: where the worst case is (sample index, time, joint) or why it was skipped.
        unit: unit of ``value`` and ``limit``, e.g. ``"m"``, ``"rad"``, ``"x limit"``.
        relation: ``"<="``, ``">="`` or ``">"``.
        sample: index of the worst sample in the plan's points, or ``None``.
    """

    name: str
    value: float
    limit: float | None
    passed: bool
    detail: str = ""
    unit: str = ""
    relation: str = "<="
    sample: int | None = None


def judge(
    name: str,
    value: float,
    limit: float | None,
    *,
    unit: str = "",
    relation: str = "<=",
    detail: str = "",
    sample: int | None = None,
) -> CheckItem:
    """Build a :class:`CheckItem`, deciding ``passed`` from value, limit and relation."""
    value = float(value)
    if limit is None:
        passed = math.isfinite(value)
    else:
        limit = float(limit)
        passed = math.isfinite(value) and bool(RELATIONS[relation](value, limit))
    return CheckItem(name, value, limit, passed, detail, unit, relation, sample)
