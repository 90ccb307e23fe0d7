"""experiments.report: the run matrix, skipping complete runs, the report and the README section."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import planner
from experiments.report import (
    BEGIN,
    CASE_NAMES,
    END,
    Run,
    distinct_terrains,
    main,
    seed_note,
    swing_figures,
)
from experiments.rundir import read_status
from planner.presets import build_preset


def test_report_runs_the_matrix_once_and_writes_the_report_and_readme_section(tmp_path: Path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{BEGIN}\nold\n{END}\n\ntail\n")
    out = tmp_path / "report"
    # mocap_board at the paper's parameters fails fast (heel-to-toe plan: the IK loses the swinging
    # foot's orientation at step 1 with the ankle at its dorsiflexion limit)
    assert (
        main(["--out", str(out), "--cases", "mocap_board", "--seeds", "1", "--jobs", "2", "--readme", str(readme)]) == 0
    )
    first = capsys.readouterr().out
    assert "0 of 3 runs reused" in first
    for ds in ("0", "0.25", "0.5"):
        run = Run(CASE_NAMES["mocap_board"], 0, float(ds))
        assert read_status(out / "runs" / run.name)["status"] == "failed"
        metrics = json.loads((out / "runs" / run.name / "metrics.json").read_text())
        assert metrics["failure"]["kind"] == "unreachable" and "unreachable" in metrics["failure"]["message"]
    report = (out / "report.md").read_text()
    assert "## mocap_board" in report and "Failures (exactly why)" in report and "predicted least mu" in report
    text = readme.read_text()
    assert "old" not in text and "mocap_board | 0 of 1" in text and text.endswith("tail\n")
    assert "IK out of reach at step 1: left_ankle_pitch at its limit (left foot orientation missed)" in text
    # a second call re-runs nothing (failed runs are deterministic)
    assert main(["--out", str(out), "--cases", "mocap_board", "--seeds", "1"]) == 0
    assert "3 of 3 runs reused (same configuration hash); running 0" in capsys.readouterr().out


def test_unknown_cases_are_rejected(tmp_path: Path, capsys):
    assert main(["--out", str(tmp_path), "--cases", "moon"]) == 2
    assert "valid:" in capsys.readouterr().err


def test_swing_figures_measure_each_swing_and_its_peak_acceleration() -> None:
    # left foot: lifts at t = 0.2, lands at 0.5 (0.3 s); right foot: lifts at 0.6, lands at 0.8 (0.2 s)
    t = np.round(np.arange(0.0, 1.0, 0.1), 10)
    left = [True, True, False, False, False, True, True, True, True, True]
    right = [True] * 6 + [False, False, True, True]
    acc_l = np.zeros((10, 3))
    acc_l[3] = [3.0, 0.0, 4.0]  # norm 5 while swinging
    acc_r = np.zeros((10, 3))
    acc_r[0] = [100.0, 0.0, 0.0]  # in stance: not a swing acceleration
    acc_r[6] = [0.0, 2.0, 0.0]
    plan = {
        "footholds": [
            {"foot": "left", "land_time": 0.0, "lift_time": 0.2},
            {"foot": "right", "land_time": 0.0, "lift_time": 0.6},
            {"foot": "left", "land_time": 0.5, "lift_time": None},
            {"foot": "right", "land_time": 0.8, "lift_time": None},
        ],
        "trajectory": {
            "t": t.tolist(),
            "left_contact": left,
            "right_contact": right,
            "left_foot_acceleration": acc_l.tolist(),
            "right_foot_acceleration": acc_r.tolist(),
        },
    }
    duration, peak = swing_figures(plan)
    assert duration == pytest.approx(0.25)  # median of 0.3 and 0.2
    assert peak == pytest.approx(5.0)
    assert swing_figures({"footholds": [], "trajectory": {}}) == (None, None)


def test_longer_windows_shorten_the_planned_swing_and_raise_its_acceleration() -> None:
    figures = []
    for ds in ("0", "0.5"):
        plan = planner.plan(build_preset("flat", overrides={"n_steps": "4", "double_support_fraction": ds}))
        figures.append(swing_figures(json.loads(plan.to_json())))
    (swing0, acc0), (swing5, acc5) = figures
    assert swing5 < 0.7 * swing0 and acc5 > 1.5 * acc0


def test_seeds_of_a_deterministic_preset_are_reported_as_one_terrain() -> None:
    assert distinct_terrains(CASE_NAMES["concave"], 5, noise=0.0) == 1
    assert distinct_terrains(CASE_NAMES["concave"], 5, noise=0.001) == 5  # the noise is drawn per seed
    assert distinct_terrains(CASE_NAMES["inclined_rolls"], 5, noise=0.0) == 5  # random rolls per seed
    assert seed_note(5, 5, 1) == "5 of 5 (1 terrain)"
    assert seed_note(3, 5, 5) == "3 of 5"


def test_a_run_is_reused_only_when_its_configuration_hash_is_the_same(tmp_path: Path, capsys) -> None:
    out = tmp_path / "report"
    args = ["--out", str(out), "--cases", "mocap_board", "--seeds", "1", "--ds", "0.25", "--jobs", "1"]
    run = out / "runs" / Run(CASE_NAMES["mocap_board"], 0, 0.25).name
    assert main(args) == 0
    assert "0 of 1 runs reused" in capsys.readouterr().out
    first = json.loads((run / "manifest.json").read_text())["config_hash"]
    assert main(args) == 0
    assert "1 of 1 runs reused" in capsys.readouterr().out
    assert "1 of 1 runs were reused from earlier invocations" in (out / "report.md").read_text()
    # another noise level is another walk: re-run, never reported as the old one
    assert main([*args, "--terrain-noise", "0.001"]) == 0
    assert "0 of 1 runs reused" in capsys.readouterr().out
    manifest = json.loads((run / "manifest.json").read_text())
    assert (
        manifest["config_hash"] != first and manifest["config"]["resolved"]["perturbations"]["terrain_noise"] == 0.001
    )
    assert "heightfield noise unknown to the planner: 1 mm" in (out / "report.md").read_text()


def test_the_report_reads_finished_runs_only_and_reports_a_partial_video(tmp_path: Path) -> None:
    from experiments.report import Layout, Options, terrain_table, write_report
    from sim.render import VideoWriter

    root = tmp_path / "runs"
    case = CASE_NAMES["concave"]
    done, cut = root / Run(case, 0, 0.25).name, root / Run(case, 1, 0.25).name
    for d, status in ((done, "failed"), (cut, "interrupted")):
        d.mkdir(parents=True)
        (d / "status.json").write_text(json.dumps({"status": status}))
        failure = {"kind": "fell", "message": "fell: torso tilted", "time": 2.0, "step": 3}
        failure |= {"quantity": "torso tilt", "value": 0.8, "limit": 0.785, "joints": []}
        (d / "metrics.json").write_text(json.dumps({"fell": True, "failure": failure, "steps_planned": 10}))
    with VideoWriter(done / "walk.partial.mp4") as video:  # what a run that raised leaves
        for _ in range(3):
            video.append(np.zeros((16, 16, 3), dtype=np.uint8))
    assert (done / "walk.partial.mp4").is_file() and not (done / "walk.mp4").exists()
    layout = Layout(root, (case,), 2, (0.25,), Options())
    _, summary = terrain_table(layout, case)
    assert summary["runs"] == 1  # the interrupted run is not counted, as a failure or at all
    assert summary["reasons"] == ["fell at step 3 (torso tilt 0.8, limit 0.785)"]
    report = tmp_path / "report"
    write_report(layout, report)
    text = (report / "report.md").read_text()
    assert "Video (partial: the run ended early)" in text and "No video" not in text


def test_the_friction_table_puts_the_measured_demand_next_to_the_prediction_and_their_ratio(tmp_path: Path) -> None:
    from experiments.report import Layout, Options, feasibility_table
    from planner.feasibility import check_plan
    from planner.spec import spec_to_dict

    case = CASE_NAMES["concave"]
    spec = build_preset("flat", overrides={"n_steps": "3"})
    plan = planner.plan(spec)
    run = tmp_path / "runs" / Run(case, 0, 0.25).name
    run.mkdir(parents=True)
    (run / "status.json").write_text(json.dumps({"status": "done"}))
    (run / "metrics.json").write_text(json.dumps({"failure": None}))
    (run / "manifest.json").write_text(
        json.dumps({"config": {"spec": spec_to_dict(spec)}, "body": {"sole": [0.24, 0.1]}})
    )
    t = np.asarray(plan.trajectory.t)
    use = np.full(t.size, 0.3)  # a measured |F_t|/F_n of 0.3 mu everywhere
    np.savez(run / "log.npz", t=t, left_net_friction_use=use, right_net_friction_use=use)
    lines = feasibility_table(Layout(tmp_path / "runs", (case,), 1, (0.25,), Options()), case)
    assert "measured / predicted" in lines[0]
    checks = check_plan(plan)
    for line, c in zip(lines[2:], checks, strict=True):
        cells = [x.strip() for x in line.split("|")[1:-1]]
        assert float(cells[4]) == pytest.approx(0.3)
        assert float(cells[5]) == pytest.approx(0.3 / c.mu_required, rel=1e-2)
