"""Robustness sweeps: python -m experiments.sweep (axes, grid, executors, resume, summary)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import planner
from experiments.config import EpisodeConfig
from experiments.errors import ConfigError
from experiments.sweep import TRIALS_FILE, main, read_records
from experiments.sweep_summary import summarise
from experiments.trials import Axis, build_grid, parse_axis

TIMING = {"wall_time", "real_time_factor", "qp_solve_time_median", "qp_solve_time_p99"}
BASE = EpisodeConfig(preset="flat", overrides={"n_steps": "2"})


def _without_timing(record: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in record.items() if k not in TIMING}
    out["metrics"] = {k: v for k, v in record["metrics"].items() if k not in TIMING}
    return out


def test_axes_parse_and_refuse_bad_values() -> None:
    assert parse_axis("push_dvy=0.1,0.3") == Axis("push_dvy", (0.1, 0.3))
    assert parse_axis("delay=0,2") == Axis("delay", (0, 2))
    assert parse_axis("friction=0.4,1").values == ("0.4", "1")  # a --set key, checked by the spec
    assert parse_axis("controller.friction_safety=0.85,1").values == (0.85, 1)
    with pytest.raises(ConfigError, match="not a controller setting"):
        parse_axis("controller.bogus=1")
    (nominal, tuned) = build_grid(BASE, [parse_axis("controller.friction_safety=0.85")], seeds=1)
    assert nominal.baseline and nominal.config.controller.friction_safety == 0.7
    assert tuned.config.controller.friction_safety == 0.85 and tuned.hash != nominal.hash
    for bad, needle in [
        ("push_dvy", "NAME=V1"),
        ("delay=1.5", "integers"),
        ("mass_error=a", "numbers"),
        ("x=1,1", "repeated"),
    ]:
        with pytest.raises(ConfigError, match=needle):
            parse_axis(bad)


def test_the_grid_is_the_product_times_the_seeds_with_the_baseline_added() -> None:
    trials = build_grid(BASE, [parse_axis("push_dvy=0.1,0.3"), parse_axis("delay=1,2")], seeds=2)
    assert len(trials) == 2 * (4 + 1)
    baseline = [t for t in trials if t.baseline]
    assert [t.seed for t in baseline] == [0, 1]
    assert all(t.config.perturbations.pushes == () and t.config.perturbations.delay == 0 for t in baseline)
    assert len({t.hash for t in trials}) == len(trials)  # every trial its own hash
    pushed = next(t for t in trials if t.values == {"push_dvy": 0.3, "delay": 2} and t.seed == 1)
    (push,) = pushed.config.perturbations.pushes
    assert push.dv == (0.0, 0.3) and push.step == 2 and pushed.config.perturbations.delay == 2
    # a grid that already holds the nominal point gets no second baseline
    assert len(build_grid(BASE, [parse_axis("delay=0,1")], seeds=1)) == 2
    # a preset parameter's nominal value is the preset's own (fitted to the robot)
    (base_trial, _) = build_grid(BASE, [parse_axis("apex_velocity=0.5")], seeds=1)
    assert base_trial.baseline and base_trial.values == {"apex_velocity": 0.45}
    # a dotted spec path's nominal value is the resolved spec's: its "0" is the baseline
    at_rest, soft = build_grid(BASE, [parse_axis("swing.touchdown_speed=0,0.25")], seeds=1)
    assert at_rest.baseline and not soft.baseline
    assert soft.config.overrides["swing.touchdown_speed"] == "0.25"


def test_a_bad_set_axis_is_refused_when_the_grid_is_built() -> None:
    with pytest.raises(planner.SpecError):
        build_grid(BASE, [parse_axis("friction=-1")], seeds=1)
    with pytest.raises(ConfigError, match="twice"):
        build_grid(BASE, [parse_axis("delay=1"), parse_axis("delay=2")], seeds=1)


def _record(values: dict[str, Any], survived: bool, baseline: bool = False) -> dict[str, Any]:
    return {
        "axes": values,
        "survived": survived,
        "baseline": baseline,
        "failure": None if survived else {"kind": "fell"},
        "metrics": {"friction_margin_p05": 0.3, "com_error_rms": 0.01, "landing_error_max": 0.002},
    }


def test_the_summary_finds_the_largest_push_survived_in_each_direction() -> None:
    records = [_record({"push_dvx": 0.0, "push_dvy": 0.0}, True, baseline=True)]
    for dvy, ok in [(0.1, True), (0.2, True), (0.3, False), (-0.1, True), (-0.2, False), (-0.3, False)]:
        records.append(_record({"push_dvx": 0.0, "push_dvy": dvy}, ok))
    s = summarise(records, ["push_dvx", "push_dvy"], {"push_dvx": 0.0, "push_dvy": 0.0})
    assert s["push_directions"]["90"] == {"largest_survived": 0.2, "smallest_failed": 0.3}
    assert s["push_directions"]["270"] == {"largest_survived": 0.1, "smallest_failed": 0.2}
    ext = s["per_axis"]["push_dvy"]["extremes"]
    assert ext["up"]["largest_survived"] == 0.2 and ext["down"]["smallest_failed"] == -0.2
    assert s["baseline"]["rate"] == 1.0 and s["perturbed"]["survived"] == 3
    assert s["failures"] == {"fell": 3}
    assert s["pairs"]["push_dvx x push_dvy"]["rate"][0][0] == 0.0  # dvy -0.3 failed


def test_a_push_given_by_magnitude_and_direction_is_the_cartesian_push() -> None:
    polar = build_grid(BASE, [parse_axis("push_dv=0.3"), parse_axis("push_direction_deg=90,135")], seeds=1)
    (cartesian,) = [t for t in build_grid(BASE, [parse_axis("push_dvy=0.3")], seeds=1) if not t.baseline]
    left, back_left = [t for t in polar if not t.baseline]
    assert left.config.perturbations.pushes[0].dv == (0.0, 0.3)  # cos 90 deg rounded to 0
    assert left.hash == cartesian.hash  # the same episode, so a resumed sweep runs it once
    dvx, dvy = back_left.config.perturbations.pushes[0].dv
    assert dvx == pytest.approx(-0.3 / 2**0.5, abs=1e-12) and dvy == pytest.approx(0.3 / 2**0.5, abs=1e-12)
    (baseline,) = [t for t in polar if t.baseline]
    assert baseline.config.perturbations.pushes == ()
    with pytest.raises(ConfigError, match="mixes the two forms"):
        build_grid(BASE, [parse_axis("push_dv=0.3"), parse_axis("push_dvx=0.1")], seeds=1)
    with pytest.raises(ConfigError, match="negative"):
        build_grid(BASE, [parse_axis("push_dv=-0.3")], seeds=1)


def test_the_summary_bins_polar_pushes_by_direction() -> None:
    records = [_record({"push_dv": 0.0, "push_direction_deg": 0.0}, True, baseline=True)]
    for dv, deg, ok in [(0.3, 45, True), (0.6, 45, False), (0.3, 225, False), (0.6, 225, False)]:
        records.append(_record({"push_dv": dv, "push_direction_deg": deg}, ok))
    s = summarise(records, ["push_dv", "push_direction_deg"], {"push_dv": 0.0, "push_direction_deg": 0.0})
    assert s["push_directions"]["45"] == {"largest_survived": 0.3, "smallest_failed": 0.6}
    assert s["push_directions"]["225"] == {"largest_survived": None, "smallest_failed": 0.3}


def test_the_sweep_command_writes_its_files_resumes_and_ray_gives_identical_records(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--preset", "flat", "--set", "n_steps=3", "--axis", "push_dvy=0,0.3", "--seeds", "2", "--jobs", "2"]
    out = tmp_path / "process"
    assert main([*args, "--out", str(out)]) == 0
    records = read_records(out / TRIALS_FILE)
    assert len(records) == 4 and {r["seed"] for r in records} == {0, 1}
    assert all(r["survived"] for r in records if r["baseline"])
    for name in ("sweep.json", "summary.json", "sweep.md"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 4 and summary["per_axis"]["push_dvy"]["values"] == ["0", "0.3"]
    capsys.readouterr()
    assert main([*args, "--out", str(out)]) == 0  # every trial already there: none re-run
    assert "4 already in" in capsys.readouterr().err and len((out / TRIALS_FILE).read_text().splitlines()) == 4
    ray = tmp_path / "ray"
    assert main([*args, "--out", str(ray), "--executor", "ray"]) == 0
    by_hash = {r["hash"]: _without_timing(r) for r in records}
    assert {r["hash"]: _without_timing(r) for r in read_records(ray / TRIALS_FILE)} == by_hash


def test_a_pair_of_axes_gets_a_heat_map(tmp_path: Path) -> None:
    args = ["--preset", "flat", "--set", "n_steps=2", "--axis", "delay=0,1", "--axis", "sensor_noise=0,0.001"]
    assert main([*args, "--out", str(tmp_path / "s")]) == 0
    assert (tmp_path / "s" / "heat_delay_sensor_noise.png").stat().st_size > 1000
    assert "### delay x sensor_noise" in (tmp_path / "s" / "sweep.md").read_text()


def test_one_ctrl_c_stops_the_sweep_cleanly_and_a_rerun_finishes_it(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "experiments.sweep", "--preset", "flat", "--set", "n_steps=2"]
    cmd += ["--axis", "delay=0,1,2,3,4,5", "--jobs", "1", "--out", str(out)]
    env = {**os.environ, "MUJOCO_GL": "disable"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(read_records(out / TRIALS_FILE)) < 1:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    kept = read_records(out / TRIALS_FILE)
    assert 1 <= len(kept) < 6
    assert not (out / "summary.json").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    assert f"{len(kept)} already in" in done.stderr and len(read_records(out / TRIALS_FILE)) == 6


def test_the_robustness_section_is_generated_from_its_sweeps(tmp_path: Path) -> None:
    from experiments import robustness

    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{robustness.BEGIN}\nold\n{robustness.END}\n\nafter\n")
    doc = tmp_path / "docs" / "robustness.md"
    args = ["--out", str(tmp_path / "runs"), "--presets", "flat", "--only", "delay", "--set", "n_steps=2"]
    assert robustness.main([*args, "--doc", str(doc), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old" not in text and text.endswith("after\n") and "| flat | actuation delay (ticks) | delay 1,2,3 |" in text
    assert "| 1/1 |" in text  # the baseline, in the same grid
    assert "python -m experiments.robustness" in doc.read_text()
    assert len(read_records(tmp_path / "runs" / "flat" / "delay" / TRIALS_FILE)) == 4
    assert robustness.main([*args, "--only", "gravity"]) == 2


def test_a_compared_family_is_published_one_row_per_controller_against_one_baseline() -> None:
    """push_lateral's controller.lateral_replan axis splits its grid into a 0 row and a 1 row, each
    with the grid's single baseline; a broken split (both rows from every trial) would show 3/4.
    """
    from experiments import robustness
    from experiments.trials import parse_axis

    family = next(f for f in robustness.FAMILIES if f.name == "push_lateral")
    axes = [parse_axis("push_dvy=-0.3,0.3"), parse_axis("controller.lateral_replan=0,1")]

    def rec(dvy: float, gain: float, survived: bool, baseline: bool = False) -> dict[str, object]:
        return {
            "axes": {"push_dvy": dvy, "controller.lateral_replan": gain},
            "baseline": baseline,
            "survived": survived,
            "failure": None if survived else {"kind": "fell"},
            "metrics": {"com_error_rms": 0.01 if gain else 0.02},
        }

    records = [rec(0.0, 0.0, True, baseline=True), rec(-0.3, 0, False), rec(0.3, 0, False)]
    records += [rec(-0.3, 1, True), rec(0.3, 1, True)]
    nominal = {"push_dvy": 0.0, "controller.lateral_replan": 0.0}
    entry = {"family": family, "axes": axes, "summary": {}, "dir": Path("g")}
    split = robustness._compared("push_lateral", entry, records, nominal)
    assert list(split) == ["push_lateral [lateral_replan 0]", "push_lateral [lateral_replan 1]"]
    before, after = (split[k]["summary"] for k in split)
    assert (before["perturbed"]["survived"], before["perturbed"]["trials"]) == (0, 2)
    assert (after["perturbed"]["survived"], after["perturbed"]["trials"]) == (2, 2)
    assert before["baseline"]["trials"] == after["baseline"]["trials"] == 1
    rows = robustness.table({"flat": split})
    assert "controller.lateral_replan 0 | 0/2 | 0/2 | 1/1 |" in rows[2]  # no slips measured: none counted
    assert "controller.lateral_replan 1 | 2/2 | 0/2 | 1/1 |" in rows[3]


def test_a_family_compared_on_two_settings_is_published_one_row_per_combination() -> None:
    """terrain_noise compares the touchdown speed and corner sensing: four rows, each with only its
    own trials and the grid's one baseline."""
    from experiments import robustness
    from experiments.trials import parse_axis

    family = next(f for f in robustness.FAMILIES if f.name == "terrain_noise")
    assert family.compare == ("swing.touchdown_speed", "controller.corner_sensing")
    assert family.seeds >= 10
    axes = [parse_axis(a) for a in family.grids[0]]
    nominal = {"terrain_noise": 0.0, "swing.touchdown_speed": 0.0, "controller.corner_sensing": 0}

    def rec(td: str, cs: int, survived: bool, baseline: bool = False) -> dict[str, object]:
        noise = 0.0 if baseline else 0.005
        return {
            "axes": {"terrain_noise": noise, "swing.touchdown_speed": td, "controller.corner_sensing": cs},
            "baseline": baseline,
            "survived": survived,
            "failure": None if survived else {"kind": "fell"},
            "metrics": {"slip_events": cs},
        }

    records = [rec("0", 0, True, baseline=True), rec("0", 0, False), rec("0.25", 0, True)]
    records += [rec("0", 1, True), rec("0.25", 1, True), rec("0.25", 1, True)]
    entry = {"family": family, "axes": axes, "summary": {}, "dir": Path("g")}
    split = robustness._compared("terrain_noise", entry, records, nominal)
    assert list(split) == [
        "terrain_noise [swing.touchdown_speed 0; corner_sensing 0]",
        "terrain_noise [swing.touchdown_speed 0; corner_sensing 1]",
        "terrain_noise [swing.touchdown_speed 0.25; corner_sensing 0]",
        "terrain_noise [swing.touchdown_speed 0.25; corner_sensing 1]",
    ]
    counts = [(e["summary"]["perturbed"]["survived"], e["summary"]["perturbed"]["trials"]) for e in split.values()]
    assert counts == [(0, 1), (1, 1), (1, 1), (2, 2)]
    assert all(e["summary"]["baseline"]["trials"] == 1 for e in split.values())
    rows = robustness.table({"flat": split})
    assert "swing.touchdown_speed 0.25; controller.corner_sensing 1 | 2/2 | 2/2 | 1/1 |" in rows[5]


def test_a_family_compares_only_its_own_axes() -> None:
    from experiments.robustness import Family

    with pytest.raises(ValueError, match="compare"):
        Family("f", (("friction=0.3,0.4", "controller.qp_fallback=0,1"),), compare="controller.qp_fallback")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="compare"):
        Family("f", (("friction=0.3,0.4",),), compare=("controller.qp_fallback",))


def test_a_family_for_some_presets_is_not_run_on_the_others(tmp_path: Path) -> None:
    from experiments import robustness
    from models.robot import DEFAULT_ROBOT

    (family,) = [f for f in robustness.FAMILIES if f.name == "push_directions"]
    assert family.presets == ("flat",)
    results, stopped = robustness.run_all(tmp_path, ["slope"], [family], {}, DEFAULT_ROBOT, executor="process", jobs=1)
    assert results == {"slope": {}} and not stopped and not (tmp_path / "slope").exists()
