#!/usr/bin/env python3
"""Write docs/parameters.md: every named threshold and tolerance, its default and its reason.

The page is generated from the parameter dataclasses themselves (field, default, and
the field's docstring or its entry in the class docstring), so the docs cannot drift
from the code; ``tests/test_docs.py`` fails when the page is stale.

    python scripts/gen_parameters_doc.py            # rewrite docs/parameters.md
    python scripts/gen_parameters_doc.py --check    # exit 1 if it is stale
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import inspect
import math
import re
import sys
import textwrap
from pathlib import Path

#: (module, class, where it is used) in the order of the data flow.
PARAMETER_CLASSES = [
    (
        "extraction.params",
        "LoadParams",
        "loading a demonstration (`cleanplan extract`, `score` and `view --demo` as `--set load.NAME=VALUE`, a batch job's `set`)",
    ),
    ("extraction.params", "ExtractionParams", "extraction (`cleanplan extract --set NAME=VALUE`)"),
    (
        "planner.tiling",
        "TilingParams",
        "synthesis (`cleanplan synthesize --set NAME=VALUE`, `plan --set tiling.NAME=VALUE`, "
        "a jobs file's `set: [tiling.NAME=VALUE]`)",
    ),
    ("planner.coverage", "CoverageParams", "the cleaning score and plan coverage"),
    (
        "planner.ik.params",
        "IKParams",
        "the IK-and-QP layer (`cleanplan plan --set ik.NAME=VALUE`, a jobs file's `set:`)",
    ),
    (
        "planner.ik.smoothing",
        "SmoothingParams",
        "the optional smoothing NLP (`cleanplan plan --smooth --set smoothing.NAME=VALUE`; "
        "a `smoothing.` setting without `--smooth` is refused, exit 2)",
    ),
    (
        "planner.timing.inputs",
        "TimingParams",
        "timing (`cleanplan plan --set timing.NAME=VALUE`, a jobs file's `set:`)",
    ),
    (
        "planner.checks.tolerances",
        "CheckTolerances",
        "the independent check (`cleanplan check --set NAME=VALUE`)",
    ),
    (
        "planner.export.goal",
        "GoalParams",
        "the FollowJointTrajectory goal (`cleanplan export --goal`)",
    ),
    ("planner.view.scene", "ViewParams", "the 3D viewer and its page (`cleanplan view`)"),
    ("planner.reach.grid", "ReachParams", "the reach map (`cleanplan reach`, `run_reach`)"),
    ("planner.reach.solver", "PointParams", "the reach map's per-point IK (`ReachParams.point`)"),
    (
        "planner.reach.collision",
        "CollisionParams",
        "the table slab under a surface (`table_placement`: the planner's collision scene and "
        "the reach map's, which judges collision with the planner's scene)",
    ),
    ("planner.reach.bases", "BaseParams", "base placement (`cleanplan reach --plan-bases`)"),
    ("planner.reach.cover", "CoverParams", "the set cover of base placement (`BaseParams`)"),
    ("planner.reach.multi", "MultiParams", "multi-base plans (`cleanplan plan --bases`)"),
    ("planner.reach.patches", "PatchParams", "the split of a path among bases (`MultiParams`)"),
    ("planner.ik.seed_nlp", "NLPSeedParams", "the NLP seed (`--set ik.seed_method=nlp`)"),
]

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "parameters.md"


def _field_docs(cls: type) -> dict[str, str]:
    """Docstrings of a dataclass's fields: attribute docstrings, else class-docstring entries."""
    docs: dict[str, str] = {}
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        tree = None
    if tree is not None:
        body = tree.body[0].body  # type: ignore[attr-defined]
        for prev, node in zip(body, body[1:], strict=False):
            if (
                isinstance(prev, ast.AnnAssign)
                and isinstance(prev.target, ast.Name)
                and isinstance(node, ast.Expr)
                and isinstance(node.value, ast.Constant)
                and isinstance(node.value.value, str)
            ):
                docs[prev.target.id] = " ".join(node.value.value.split())
    lines = (inspect.getdoc(cls) or "").splitlines()
    names = [f.name for f in dataclasses.fields(cls)]
    for name in names:
        if name in docs:
            continue
        entry = re.compile(rf"^(\s*)(?:[\w, ]*\b){re.escape(name)}\b[\w, ]*:\s*(.*)$")
        for i, line in enumerate(lines):
            m = entry.match(line)
            if not m:
                continue
            # the entry's text: its first line, then every line indented deeper than it
            indent, parts = len(m.group(1)), [m.group(2)]
            for more in lines[i + 1 :]:
                if not more.strip() or len(more) - len(more.lstrip()) <= indent:
                    break
                parts.append(more)
            docs[name] = " ".join(" ".join(parts).split())
            break
    return docs


def _compact(value: object, base: object) -> str:
    """A nested parameter class (it has its own section) as ``Name(k=v, ...)`` with only
    what differs from ``base``, its class's defaults, recursively."""
    diff = []
    for f in dataclasses.fields(value):  # type: ignore[arg-type]
        v, b = getattr(value, f.name), getattr(base, f.name)
        if v == b:
            continue
        text = _compact(v, b) if dataclasses.is_dataclass(v) and type(v) is type(b) else repr(v)
        diff.append(f"{f.name}={text}")
    return f"{type(value).__name__}({', '.join(diff)})"


def _default(field: dataclasses.Field) -> str:
    if field.default is not dataclasses.MISSING:
        value = field.default
    elif field.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        value = field.default_factory()  # type: ignore[misc]
    else:
        return "(required)"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf"
        # 6 digits, or up to 12 where they write the value exactly (1 + 1e-9 is not "1");
        # an irrational default (an angle of pi/4) keeps 6 and its reason gives degrees
        for text in (f"{value:.6g}", f"{value:.12g}"):
            if float(text) == value:
                return text
        return f"{value:.6g}"
    if dataclasses.is_dataclass(value):
        pairs = [(f.name, getattr(value, f.name)) for f in dataclasses.fields(value)]
        try:
            base = type(value)()
        except TypeError:  # no defaults of its own (FiniteDifferenceTolerance): --set's form
            return ", ".join(f"{k}={v!r}" for k, v in pairs)
        return _compact(value, base)
    return repr(value)


def _ranges(module: object) -> dict[str, str]:
    """Field name -> its accepted range as text, from the module's tables of ranges
    (``IK_RANGES``, ``TIMING_RANGES``, ``EXTRACTION_RANGES``, the check's ``RANGES``:
    ``(low, high)`` with both ends included, or ``(low, high, closed)`` with the low end
    included when ``closed``)."""
    out: dict[str, str] = {}
    for attr in sorted(vars(module)):
        table = getattr(module, attr)
        if not (attr.endswith("RANGES") and isinstance(table, dict)):
            continue
        if attr == "FD_RANGES":
            # the keys of a FiniteDifferenceTolerance value (fd_velocity=relative=...,
            # jerk_factor=...), not the check's fields: its jerk_factor is another one
            continue
        for key, spec in table.items():
            if not (isinstance(spec, tuple) and len(spec) in (2, 3)):
                continue
            low, high = spec[0], spec[1]
            bracket = "[" if len(spec) == 2 or spec[2] else "("
            out.setdefault(str(key), f"{bracket}{low:g}, {high:g}]")
    return out


def render() -> str:
    lines = [
        "# Parameters and tolerances",
        "",
        "Every threshold and tolerance of cleanplan is a named field of a frozen dataclass,",
        "with a default and the reason for it. This page is generated from the code by",
        "`scripts/gen_parameters_doc.py`; a test fails when it is stale. Units are SI.",
        "The range column, where a table shows one, is the accepted range (`--set` outside",
        "it exits 2 naming the field); other bounds are stated in the reason.",
        "",
    ]
    for module, name, where in PARAMETER_CLASSES:
        mod = importlib.import_module(module)
        cls = getattr(mod, name)
        docs = _field_docs(cls)
        ranges = _ranges(mod)
        fields = [f for f in dataclasses.fields(cls) if not f.name.startswith("_") and f.init]
        ranged = any(f.name in ranges for f in fields)
        lines += [
            f"## `{module}.{name}`",
            "",
            f"Used by {where}.",
            "",
            "| name | default | range | meaning and reason |"
            if ranged
            else "| name | default | meaning and reason |",
            "|---|---|---|---|" if ranged else "|---|---|---|",
        ]
        for f in fields:
            desc = docs.get(f.name, "").replace("|", "\\|")
            cell = f" {ranges[f.name]} |" if f.name in ranges else " |" if ranged else ""
            lines.append(f"| `{f.name}` | `{_default(f)}` |{cell} {desc} |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="exit 1 when docs/parameters.md is stale"
    )
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = OUT.read_text() if OUT.exists() else ""
        if current != text:
            print(f"{OUT} is stale: run python scripts/gen_parameters_doc.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
