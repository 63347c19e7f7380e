"""YAML input files read strictly: a mapping that repeats a key is an error.

PyYAML's ``safe_load`` keeps the last of two equal keys without a word, so a surface file
with ``size:`` twice would be read with its second size. :func:`load_yaml` reads like
``safe_load`` and raises :class:`yaml.constructor.ConstructorError` (a ``yaml.YAMLError``,
with the line of the repeated key) instead, which every reader already reports as
malformed YAML.

A plain scalar such as ``1e9``, ``1.0e9`` or ``5E-3`` is a number in YAML 1.2 (and JSON,
and Python) but text in YAML 1.1, which PyYAML follows (its floats need a dot and a signed
exponent, ``1.0e+9``). It is read as :class:`ExponentNumber`: the text itself (a job id
``1e3`` or a name stays what was written), which the readers of numbers (a surface's
size, origin, normal and yaw) take as the number it spells, where a quoted ``"0.3"`` is
still refused.
"""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.constructor import ConstructorError


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` whose mappings refuse a repeated key."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # '<<' merges another mapping: its keys may be overridden
            key = self.construct_object(key_node, deep=deep)
            try:
                repeated = key in seen
            except TypeError:  # an unhashable key: SafeLoader's own error follows
                break
            if repeated:
                raise ConstructorError(
                    "while reading a mapping",
                    node.start_mark,
                    f"found the key {key!r} twice",
                    key_node.start_mark,
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


#: Numbers with an exponent that YAML 1.1 leaves as strings (no dot, or no sign).
_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
#: The tag of :class:`ExponentNumber` scalars.
EXPONENT_TAG = "tag:cleanplan,2026:exponent-number"


class ExponentNumber(str):
    """A plain (unquoted) YAML scalar that YAML 1.2 reads as a number and YAML 1.1 as text,
    such as ``1e9``: the text, which a reader of numbers may take as ``float(it)``."""


_UniqueKeyLoader.add_implicit_resolver(EXPONENT_TAG, _EXPONENT_FLOAT, list("-+0123456789."))
_UniqueKeyLoader.add_constructor(
    EXPONENT_TAG, lambda loader, node: ExponentNumber(loader.construct_scalar(node))
)


def load_yaml(text: str) -> Any:
    """``yaml.safe_load(text)``, but a mapping that repeats a key raises ConstructorError."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
