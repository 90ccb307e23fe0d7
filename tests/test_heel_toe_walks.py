"""Heel-to-toe walking at the paper's step length (issue 11): the rockers, the band surface and the
lateral replanning carry the biped over 0.6 m steps at 0.8 m/s on flat ground, which flat feet
cannot reach; and the ``experiments.heel_toe`` command that publishes the acceptance walks."""

from __future__ import annotations

from pathlib import Path

import pytest

from controllers.wbc import WBCConfig
from experiments import heel_toe
from experiments.config import EpisodeConfig
from experiments.errors import ExperimentError
from experiments.report import _resolve
from experiments.walk import WalkConfig, build_parser, config_from_args, run_walk


def _episode(case: str, gait: str, steps: str | None = None) -> EpisodeConfig:
    run = heel_toe.Run(heel_toe.CASE_NAMES[case], gait, 0)
    episode = run.config(Path("unused")).episode
    if steps is None:
        return episode
    return EpisodeConfig(
        preset=episode.preset, overrides={**episode.overrides, "n_steps": steps}, controller=episode.controller
    )


@pytest.mark.slow
def test_heel_to_toe_walks_0_6_m_steps_at_0_8_m_per_s_where_flat_feet_are_out_of_reach(tmp_path: Path) -> None:
    today = run_walk(WalkConfig(out=tmp_path / "today", episode=_episode("flat_0.6", "today", "6"), progress=False))
    assert today.metrics["failure"]["kind"] == "unreachable"
    m = run_walk(
        WalkConfig(out=tmp_path / "heel_toe", episode=_episode("flat_0.6", "heel_toe", "6"), progress=False)
    ).metrics
    assert m["fell"] is False and m["failure"] is None, m["failure"]
    assert m["steps_completed"] == m["steps_planned"] == 6
    assert m["slip_events"] == 0 and m["qp_failures"] == 0
    assert m["com_error_rms"] <= 0.03 and m["landing_error_max"] <= 0.02
    assert m["friction_margin_p05"] >= 0.15


def test_every_heel_to_toe_run_is_its_own_command_line() -> None:
    runs = heel_toe.runs_of(heel_toe.CASES, seeds=5)
    assert len({r.name for r in runs}) == len(runs)
    assert sum(r.case.name == "inclined" for r in runs) == 10  # 5 seeds x 2 gaits
    assert sum(r.case.name == "mocap_board" for r in runs) == 2  # no random terrain: one seed
    run = heel_toe.Run(heel_toe.CASE_NAMES["flat_0.7"], "heel_toe", 0)
    config = run.config(Path("/tmp/x"))
    assert config.episode.controller == WBCConfig(
        lateral_replan=heel_toe.LATERAL_REPLAN, dynamic_filter=heel_toe.DYNAMIC_FILTER
    )
    expected = {**dict(heel_toe.HEEL_TOE), "start.duration": "0.4"}  # the case's own extra wins
    assert expected.items() <= config.episode.overrides.items()
    args = build_parser().parse_args(list(run.command(Path("/tmp/x"))[3:]))
    assert _resolve(config_from_args(args)).hash == _resolve(config).hash
    today = heel_toe.Run(heel_toe.CASE_NAMES["flat_0.7"], "today", 0)
    assert today.config(Path("/tmp/x")).episode.controller == WBCConfig()
    assert "reach.rockers" not in today.overrides()
    board = heel_toe.Run(heel_toe.CASE_NAMES["mocap_board"], "heel_toe", 0)  # a case with its own clock
    config = board.config(Path("/tmp/x"))
    assert config.episode.controller.retime == heel_toe.MOCAP_RETIME > 0
    command = board.command(Path("/tmp/x"))
    assert "--retime" in command
    assert _resolve(config_from_args(build_parser().parse_args(list(command[3:])))).hash == _resolve(config).hash
    assert heel_toe.Run(heel_toe.CASE_NAMES["mocap_board"], "today", 0).config(Path("/tmp/x")).episode.controller == (
        WBCConfig()
    )


def test_the_heel_to_toe_command_refuses_bad_input_and_reads_only_finished_runs(tmp_path: Path, capsys) -> None:
    assert heel_toe.main(["--out", str(tmp_path), "--only", "nope"]) == 2
    assert "unknown case" in capsys.readouterr().err
    assert heel_toe.main(["--out", str(tmp_path), "--seeds", "0"]) == 2
    rows = heel_toe.table(tmp_path, [heel_toe.CASE_NAMES["mocap_board"]], 1)
    assert "not run" in rows[2] and "not run" in rows[3]
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    with pytest.raises(ExperimentError, match="heel_toe:begin"):
        heel_toe.update_readme(readme, rows, tmp_path / "doc.md", "cmd")


def test_a_partial_or_undocumented_readme_update_is_refused(tmp_path: Path, capsys) -> None:
    assert heel_toe.main(["--out", str(tmp_path), "--readme", str(tmp_path / "R.md")]) == 2
    assert "--readme needs --doc" in capsys.readouterr().err
    args = ["--out", str(tmp_path), "--doc", str(tmp_path / "d.md"), "--readme", str(tmp_path / "R.md")]
    assert heel_toe.main([*args, "--only", "flat_0.7"]) == 2
    assert "partial table" in capsys.readouterr().err
