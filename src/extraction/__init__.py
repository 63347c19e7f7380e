"""Demonstration -> cleaning pattern (Elliott, Xu, Cakmak, Sec. III-C to III-E).

Public data types: :class:`Surface`, :class:`Demonstration`,
:class:`CleaningPattern`. The planner depends on these and nothing else.
"""

from .demonstration import Demonstration
from .errors import DemonstrationRejected, ExtractionError, InvalidInput
from .extract import ExtractionParams, ExtractionResult, extract_pattern
from .load import LoadParams, load_demonstration
from .pattern import CleaningPattern, load_pattern, save_pattern
from .surface import Surface, load_surface

__all__ = [
    "CleaningPattern",
    "Demonstration",
    "DemonstrationRejected",
    "ExtractionError",
    "ExtractionParams",
    "ExtractionResult",
    "InvalidInput",
    "LoadParams",
    "Surface",
    "extract_pattern",
    "load_demonstration",
    "load_pattern",
    "load_surface",
    "save_pattern",
]
