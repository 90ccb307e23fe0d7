"""``python -m planner``: round trips, clear errors, no tracebacks, partial plans on failure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planner.cli import main
from planner.exitcodes import PLAN as EXIT_PLAN
from planner.exitcodes import USAGE as EXIT_USAGE
from planner.spec import load_spec


def test_preset_to_spec_to_plan_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    spec_path = tmp_path / "slope.toml"
    assert (
        main(["preset", "slope", "--seed", "3", "--set", "n_steps=6", "--set", "slope_deg=5", "--out", str(spec_path)])
        == 0
    )
    spec = load_spec(spec_path)
    assert len(spec.steps) == 6
    plan_path = tmp_path / "plan.json"
    assert main(["plan", str(spec_path), "--out", str(plan_path), "--plot", str(tmp_path / "plots")]) == 0
    d = json.loads(plan_path.read_text())
    assert d["complete"] is True and len(d["steps"]) == 6
    assert sorted(p.name for p in (tmp_path / "plots").glob("*.png")) == [
        "phase_lateral.png",
        "phase_sagittal.png",
        "side_view.png",
        "time_profiles.png",
        "top_view.png",
    ]
    out = capsys.readouterr().out
    assert "velocity peaks" in out and "iterations" in out


def test_presets_command_lists_every_preset(capsys: pytest.CaptureFixture[str]):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in ("flat", "slope", "concave", "convex", "valley", "hill", "inclined", "mocap_board"):
        assert name in out


def test_an_invalid_spec_exits_2_with_every_problem_and_no_traceback(tmp_path: Path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\ngravity = nan\n[[steps]]\nx = 0.0\nz = 0.0\napex_velocity = -1\n')
    proc = subprocess.run(
        [sys.executable, "-m", "planner", "plan", str(bad), "--out", str(tmp_path / "p.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == EXIT_USAGE
    assert "Traceback" not in proc.stderr
    for fragment in ("gravity", "steps[0].y", "steps[0].apex_velocity", "steps:"):
        assert fragment in proc.stderr
    assert not (tmp_path / "p.json").exists()


def test_a_failing_plan_exits_3_and_writes_the_partial_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    spec = tmp_path / "s.toml"
    steps = "".join(
        f"[[steps]]\nx = {0.5 * k}\nz = 0.0\napex_velocity = {v}\n" + ("y = -0.1\n" if k == 0 else "")
        for k, v in enumerate([0.5, 0.5, 2.5])
    )
    spec.write_text('name = "fails"\n[initial]\ncom_y = -0.05\n' + steps)
    out = tmp_path / "plan.json"
    assert main(["plan", str(spec), "--out", str(out)]) == EXIT_PLAN
    d = json.loads(out.read_text())
    assert d["complete"] is False and len(d["steps"]) == 2
    err = capsys.readouterr().err
    assert "partial plan" in err and "steps[1] and steps[2]" in err


def test_bad_set_syntax_and_unknown_preset_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["preset", "flat", "--set", "n_steps", "--out", str(tmp_path / "a.toml")]) == EXIT_USAGE
    assert main(["preset", "moon", "--out", str(tmp_path / "a.toml")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "KEY=VALUE" in err and "one of flat" in err


def test_a_missing_spec_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["plan", str(tmp_path / "none.toml"), "--out", str(tmp_path / "p.json")]) == EXIT_USAGE
    assert "an existing spec file" in capsys.readouterr().err


def test_the_planner_imports_no_mujoco():
    code = "import sys, planner, planner.cli, planner.plots, planner.presets; print('mujoco' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "False"


def test_the_readme_exit_code_table_is_the_one_every_command_uses() -> None:
    from planner import exitcodes

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    table = readme.split("<!-- exit-codes -->", 1)[1].split("\n\n", 1)[0]
    codes = {int(line.split("|")[1]) for line in table.splitlines() if line.startswith("| ") and line[2].isdigit()}
    constants = {v for k, v in vars(exitcodes).items() if k.isupper() and isinstance(v, int)}
    assert codes == constants == {0, 1, 2, 3, 4, 70, 130}


def test_check_says_what_the_point_mass_model_leaves_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "flat.toml"
    assert main(["preset", "flat", "--set", "n_steps=3", "--out", str(spec)]) == 0
    capsys.readouterr()
    assert main(["check", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "swing leg's momentum" in out and "touchdown impact" in out and "0.7 mu" in out
