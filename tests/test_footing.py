"""Footholds too near a height jump, found by the planner before the simulator refuses them
(:mod:`planner.footing`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import planner
from planner.body import REFERENCE_BODY
from planner.cli import main as planner_main
from planner.footing import footings, format_footing, nearest_jump
from planner.presets import build_preset
from planner.spec import spec_to_toml

SOLE = (REFERENCE_BODY.sole_length, REFERENCE_BODY.sole_width)


def _overrides(y1: str | None) -> dict[str, str]:
    """Table I's board, flat feet; with ``y1``, every foothold given (0.2 m apart) but step 1's at y1."""
    overrides = {"reach.rolling": "false", "com_surface": '"fixed"'}
    if y1 is not None:
        overrides |= {f"steps[{k}].y": f"{0.1 if k % 2 else -0.1:g}" for k in range(7)} | {"steps[1].y": y1}
    return overrides


def _board(y1: str | None = None) -> planner.Plan:
    return planner.plan(build_preset("mocap_board", overrides=_overrides(y1)))


def test_a_foothold_near_a_boards_side_is_named_with_its_jump_and_distance():
    """Table I's board is 0.7 m wide (y within +-0.35 m): a foothold at y = 0.25 m on it is 0.10 m
    from its side, where the board (0.385 m up there) drops to the ground, inside the sole's
    0.13 m reach from its centre; the preset's own plan has no foothold that close."""
    near = footings(_board("0.25"), *SOLE)
    bad = [f for f in near if not f.ok]
    assert [f.step for f in bad] == [1]
    assert bad[0].distance == pytest.approx(0.10, abs=1e-3)
    assert bad[0].at[1] == pytest.approx(0.35, abs=1e-9) and bad[0].jump > 0.3
    assert "steps[1]" in format_footing(near, *SOLE)
    assert all(f.ok and math.isinf(f.distance) for f in footings(_board(), *SOLE))


def test_the_nearest_jump_is_the_closest_board_edge_that_changes_height():
    p = _board()
    board = p.terrain.boards[0]
    x = board.x_min + 0.05  # 5 cm past the riser, on the board's centre line
    d, jump, qx, qy = nearest_jump(p.terrain, x, 0.0, 0.2, 0.025)
    assert d == pytest.approx(0.05, abs=1e-9) and qx == pytest.approx(board.x_min) and qy == pytest.approx(0.0)
    # the board's height at its raised edge (probed 1 um inside it, on its 14.4 deg plane)
    assert jump == pytest.approx(float(board.plane_height(board.x_min, 0.0)) - p.terrain.ground_height, abs=1e-6)
    assert nearest_jump(p.terrain, x, 0.0, 0.04, 0.025) is None  # nothing within 4 cm


def test_check_strict_fails_on_a_foothold_near_a_jump_and_writes_it_to_json(tmp_path: Path, capsys):
    spec = build_preset("mocap_board", overrides=_overrides("0.25"))
    path = tmp_path / "near.toml"
    path.write_text(spec_to_toml(spec))
    out = tmp_path / "check.json"
    assert planner_main(["check", str(path), "--strict", "--json", str(out)]) == 1
    text = capsys.readouterr().out
    assert "footing: 1 of" in text and "steps[1]" in text
    rows = json.loads(out.read_text())["footing"]
    assert [r["step"] for r in rows if not r["ok"]] == [1]
    assert all(r["distance"] is None for r in rows if r["ok"])  # no jump: JSON null, not Infinity
