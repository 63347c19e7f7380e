"""The check's own reader of the surface file a plan must be for (``--surface``).

A surface YAML (``docs/formats.md``, "Surface YAML"): ``size`` [L, W] [m], ``origin``
[x, y, z] [m], optional ``yaw`` [rad] (default 0) and ``normal`` (default [0, 0, 1]).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from extraction.io_yaml import load_yaml
from extraction.surface import NORMAL_NORM_TOLERANCE
from extraction.surface import SURFACE_KEYS_TEXT as KEYS_TEXT

from ..errors import InvalidConfig


def read_surface_file(surface: dict | str | Path) -> dict[str, Any]:
    """``{"size": (2,), "origin": (3,), "yaw": float, "normal": (3,) unit}`` of a surface.

    Raises:
        InvalidConfig: unreadable, not YAML, an unknown or malformed key, naming the file
            and the key.
    """
    source = None if isinstance(surface, dict) else str(surface)
    if isinstance(surface, dict):
        data: Any = surface
    else:
        try:
            data = load_yaml(Path(surface).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as exc:
            raise InvalidConfig(f"cannot read the surface file: {exc}", source=source) from None
        except yaml.YAMLError as exc:
            raise InvalidConfig(f"not YAML: {' '.join(str(exc).split())}", source=source) from None
        except RecursionError:
            raise InvalidConfig("not a surface: YAML nested too deeply", source=source) from None
        except ValueError as exc:  # an integer of over 4300 digits
            raise InvalidConfig(
                f"unreadable number: {str(exc).split(';')[0]}", source=source
            ) from None
    if not isinstance(data, dict):
        raise InvalidConfig(f"expected a mapping of surface keys ({KEYS_TEXT})", source=source)
    missing = [k for k in ("size", "origin") if k not in data]
    if missing:
        raise InvalidConfig(
            f"missing required key(s) {', '.join(missing)} ({KEYS_TEXT})",
            source=source,
            field=missing[0],
        )
    unknown = set(data) - {"size", "origin", "yaw", "normal"}
    if unknown:
        raise InvalidConfig(f"unknown keys {sorted(unknown)} ({KEYS_TEXT})", source=source)
    out: dict[str, Any] = {}
    for key, n, default in (("size", 2, None), ("origin", 3, None), ("normal", 3, [0, 0, 1])):
        value = data.get(key, default)
        if not (
            isinstance(value, list)
            and len(value) == n
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            and all(math.isfinite(v) for v in value)
        ):
            raise InvalidConfig(
                f"expected {n} finite numbers, got {value!r}", source=source, field=key
            )
        out[key] = np.array(value, dtype=float)
    yaw = data.get("yaw", 0.0)
    if isinstance(yaw, bool) or not isinstance(yaw, int | float) or not math.isfinite(yaw):
        raise InvalidConfig(
            f"expected a finite angle [rad], got {yaw!r}", source=source, field="yaw"
        )
    out["yaw"] = float(yaw)
    if np.any(out["size"] <= 0):
        raise InvalidConfig("expected two positive lengths [m]", source=source, field="size")
    norm = float(np.linalg.norm(out["normal"]))
    if not abs(norm - 1.0) <= NORMAL_NORM_TOLERANCE:  # the surface format's own rule
        raise InvalidConfig(
            f"expected the outward unit normal (length within {NORMAL_NORM_TOLERANCE} of 1), "
            f"got {out['normal'].tolist()} (length {norm:.6g})",
            source=source,
            field="normal",
        )
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    if (
        norm < 0.5
        or np.linalg.norm(heading - out["normal"] / norm * (heading @ out["normal"]) / norm) < 1e-6
    ):
        raise InvalidConfig(
            "expected a unit normal that yaw can define an x axis against",
            source=source,
            field="normal",
        )
    out["normal"] = out["normal"] / norm
    return out
