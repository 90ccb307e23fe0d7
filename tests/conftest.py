"""Shared fixtures: an injected random generator and small specs."""

from __future__ import annotations

import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL=egl for headless rendering before any test module imports mujoco)
from planner.spec import GaitSpec, spec_from_dict


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def lipm_spec(
    n: int = 6,
    step: float = 0.5,
    v: float = 0.5,
    h: float = 0.9,
    z: list[float] | None = None,
    ys: list[float | None] | None = None,
    com_y: float = -0.05,
    blend: float = 0.0,
    ds: float = 0.0,
    **extra: object,
) -> GaitSpec:
    """A spec on a default CoM surface (vertices at the apex points)."""
    z = z if z is not None else [0.0] * n
    ys = ys if ys is not None else [-0.1] + [None] * (n - 1)
    steps = []
    for k in range(n):
        s: dict[str, object] = {"x": k * step, "z": z[k], "apex_velocity": v}
        if ys[k] is not None:
            s["y"] = ys[k]
        steps.append(s)
    raw = {
        "name": "test",
        "com_height": h,
        "surface_blend": blend,
        "double_support_fraction": ds,
        "initial": {"com_y": com_y, "com_vy": 0.0},
        "steps": steps,
        **extra,
    }
    return spec_from_dict(raw)
