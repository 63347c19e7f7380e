"""Matrix expansion of a jobs file: one job per combination of listed values.

``matrix: {base: {...}, tool: [sponge, scrubber], surfaces: [[a.yaml], [b.yaml]]}`` makes
2 x 2 jobs, the first key varying slowest. Each job is ``defaults``, then ``base``, then
its values; its id joins its values with ``-`` (a path by its stem, a list by ``+``),
after ``base.id`` when given: ``sponge-a``, ``sponge-b``, ``scrubber-a``, ``scrubber-b``.

Ids that would collide within a matrix (``a/table.yaml`` and ``b/table.yaml`` both give
``table``) name their paths with the parent folders too, as few as tell them apart
(``a-table``, ``b-table``); ids that still collide get ``-2``, ``-3``, ... in product
order after the first. An id that collides with none is never changed, and the same
values listed twice stay a duplicate id (an error).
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
#: Most parent folders a path's part of an id names when ids collide.
MAX_FOLDER_DEPTH = 32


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
    combos = list(itertools.product(*(values for _, values in axes)))

    def derive(combo: tuple, depth: int) -> str:
        parts = [_id_part(v, depth) for v in combo]
        return "-".join(([str(prefix)] if prefix else []) + parts)

    ids = _unique_ids(combos, derive)
    out = []
    for combo, job_id in zip(combos, ids, strict=True):
        entry = {**defaults, **base, **dict(zip((k for k, _ in axes), combo, strict=True))}
        entry["id"] = job_id
        out.append((repr(job_id), entry))
    return out


def _unique_ids(combos: list[tuple], derive: Any) -> list[str]:
    """The ids of ``combos``: ``derive(combo, 0)`` where it collides with no other; else
    with parent folders of its paths, as few as make it unique (``derive(combo, depth)``);
    else with a suffix ``-2``, ``-3``, ... after the first of its kind (but not for the
    same values twice: their duplicate id is reported)."""
    ids = [derive(c, 0) for c in combos]
    fixed = {i for i, x in enumerate(ids) if ids.count(x) == 1}  # never changed
    fixed_ids = {ids[i] for i in fixed}
    groups: dict[str, list[int]] = {}
    for i in range(len(ids)):
        if i not in fixed:
            groups.setdefault(ids[i], []).append(i)
    for members in groups.values():
        distinct = [i for i in members if combos[i] not in [combos[j] for j in members if j < i]]
        last = [ids[i] for i in members]
        for depth in range(1, MAX_FOLDER_DEPTH + 1):
            new = [derive(combos[i], depth) for i in members]
            if new == last:
                break  # no more folders to tell them apart
            named = [new[members.index(i)] for i in distinct]
            if len(set(named)) == len(named) and not set(named) & fixed_ids:
                for i, x in zip(members, new, strict=True):
                    ids[i] = x
                break
            last = new
    taken = set(ids)
    seen: dict[str, list[tuple]] = {ids[i]: [combos[i]] for i in fixed}
    for i, x in enumerate(ids):
        if i in fixed:
            continue
        if x in seen and combos[i] not in seen[x]:  # the same values twice stay a duplicate
            k = 2
            while f"{x}-{k}" in taken:
                k += 1
            ids[i] = f"{x}-{k}"
            taken.add(ids[i])
        seen.setdefault(ids[i], []).append(combos[i])
    return ids


def _id_part(value: Any, depth: int = 0) -> str:
    """A value as part of a generated id: a path by its stem (after its last ``depth``
    parent folders, joined by '-'), a list joined by '+'; a ``set`` entry
    (``GROUP.NAME=VALUE``, holding '=') whole."""
    if isinstance(value, list):
        return "+".join(_id_part(v, depth) for v in value) or "none"
    if isinstance(value, dict):
        return "+".join(f"{k}={_id_part(v, depth)}" for k, v in value.items())
    if isinstance(value, bool):
        return "yes" if value else "no"
    text = str(value)
    path_like = "/" in text or ("." in text and "=" not in text)
    if isinstance(value, str) and path_like and not _is_number(text):
        path = Path(text)
        folders = [p for p in path.parent.parts if p not in ("/", ".", "..", path.anchor)]
        text = "-".join(([*folders[-depth:]] if depth else []) + [path.stem])
    return re.sub(r"[^A-Za-z0-9._+=-]", ID_FILL, text) or ID_FILL


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
