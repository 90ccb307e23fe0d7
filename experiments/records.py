"""Plain-data records on disk: JSON (strict: NaN and infinities become ``null``) and ``.npz``, both
written atomically with ordinary permissions (:mod:`planner.atomic`).
"""

from __future__ import annotations

import enum
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from planner.atomic import atomic_path, write_text


def to_jsonable(obj: Any) -> Any:
    """Plain JSON data: numpy scalars and arrays converted, enums to their values, tuples to lists,
    non-finite floats to ``None``.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value)
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically, strict about NaN (converted to null)."""
    write_text(path, json.dumps(to_jsonable(data), indent=2, allow_nan=False) + "\n")


def read_json(path: Path) -> Any:
    """The JSON at ``path``, or ``None`` when it is missing or not JSON."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def write_npz(path: Path, arrays: dict[str, np.ndarray], compress: bool = True) -> int:
    """Write an ``.npz`` atomically (compressed unless ``compress`` is False); returns its size in
    bytes.
    """
    with atomic_path(path) as tmp:
        if compress:
            np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
        else:
            np.savez(tmp, **arrays)  # type: ignore[arg-type]
        size = tmp.stat().st_size
    return size
