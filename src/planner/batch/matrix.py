"""Matrix expansion of a jobs file: one job per combination of listed values.

``matrix: {base: {...}, tool: [sponge, scrubber], surfaces: [[a.yaml], [b.yaml]]}`` makes
2 x 2 jobs, the first key varying slowest. Each job is ``defaults``, then ``base``, then
its values; its id joins its values with ``-`` (a path by its stem, a list by ``+``),
after ``base.id`` when given: ``sponge-a``, ``sponge-b``, ``scrubber-a``, ``scrubber-b``.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from typing import Any

from .jobs import JOB_KEYS, JobsFileError, check_job_keys

__all__ = ["ID_FILL", "expand_matrix"]

#: Characters of a value that cannot appear in a generated id become this.
ID_FILL = "_"


def expand_matrix(matrix: Any, defaults: dict, source: str, where: str) -> list[tuple[str, dict]]:
    """The jobs of one matrix, as ``(label, merged mapping)`` in product order.

    Args:
        matrix: the ``matrix`` mapping: ``base`` (a partial job) and keys to vary.
        defaults: the file's ``defaults`` (the base and the varied values win).
        source: the jobs file's name, for messages.
        where: ``"matrix"`` or ``"matrix[k]"``, for messages.

    Raises:
        JobsFileError: a bad base, an unknown key, or a key without a list of values.
    """
    if not isinstance(matrix, dict):
        raise JobsFileError(f"'{where}' must be a mapping", source=source)
    base = matrix.get("base") or {}
    if not isinstance(base, dict):
        raise JobsFileError(f"'{where}.base' must be a mapping", source=source)
    check_job_keys(base, source, f"{where}.base")
    axes = [(k, v) for k, v in matrix.items() if k != "base"]
    if not axes:
        raise JobsFileError(f"'{where}' has no key to vary", source=source)
    for key, values in axes:
        if key not in JOB_KEYS or key == "id":
            raise JobsFileError(
                "cannot vary this key" if key == "id" else "unknown key",
                source=source,
                job=where,
                field=str(key),
            )
        if not isinstance(values, list) or not values:
            raise JobsFileError(
                "expected a non-empty list of values", source=source, job=where, field=str(key)
            )
    prefix = base.get("id")
    out = []
    for combo in itertools.product(*(values for _, values in axes)):
        parts = [_id_part(v) for v in combo]
        job_id = "-".join(([str(prefix)] if prefix else []) + parts)
        entry = {**defaults, **base, **dict(zip((k for k, _ in axes), combo, strict=True))}
        entry["id"] = job_id
        out.append((repr(job_id), entry))
    return out


def _id_part(value: Any) -> str:
    """A value as part of a generated id: a path by its stem, a list joined by '+'."""
    if isinstance(value, list):
        return "+".join(_id_part(v) for v in value) or "none"
    if isinstance(value, dict):
        return "+".join(f"{k}={_id_part(v)}" for k, v in value.items())
    if isinstance(value, bool):
        return "yes" if value else "no"
    text = str(value)
    if isinstance(value, str) and ("/" in text or "." in text) and not _is_number(text):
        text = Path(text).stem
    return re.sub(r"[^A-Za-z0-9._+=-]", ID_FILL, text) or ID_FILL


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
