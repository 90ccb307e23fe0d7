"""Nothing stale, nothing clobbered, nothing unbounded: run directories, the report's matrix, sizes
refused before they are allocated, and the errors every command gives instead of a traceback."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import planner
from controllers.ik import solve_plan
from controllers.wbc import WholeBodyController
from experiments.budget import walk_bytes
from experiments.config import EpisodeConfig, WalkConfig, resolve
from experiments.episode import NOISE_STREAM
from experiments.metrics import METRIC_KEYS
from experiments.perturbations import MAX_NOISE
from experiments.walk import main, run_walk
from experiments.walklog import PARTIAL_DIR, TickLog, finish_log, load_log
from planner.budget import PLAN_BYTES_PER_SAMPLE, PlanTooLarge, samples
from planner.presets import build_preset
from sim.scene import REST_PENETRATION, build_scene
from sim.terrain import HeightNoise

REPO = Path(__file__).resolve().parent.parent
TINY = ["--preset", "flat", "--set", "n_steps=2", "--tail", "0", "--no-progress"]  # a 2-step walk, ~3 s
TIMING = {"tick_time", "qp_solve_time"}  # log channels that hold wall-clock times
WALL = {"wall_time", "real_time_factor", "run_wall_time", "qp_solve_time_median", "qp_solve_time_p99"}


def _cli(args: list[str], cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env, check=False
    )


@pytest.fixture(scope="module")
def tiny_walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "run"
    assert main([*TINY, "--out", str(out)]) == 0
    return out


def test_a_directory_holding_a_run_is_refused_with_exit_4(tiny_walk: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = {p: p.stat().st_mtime_ns for p in tiny_walk.rglob("*")}
    assert main([*TINY, "--out", str(tiny_walk)]) == 4
    err = capsys.readouterr().err
    assert "already holds a run" in err and "--force" in err and "Traceback" not in err
    assert {p: p.stat().st_mtime_ns for p in tiny_walk.rglob("*")} == before  # nothing touched


def test_force_replaces_the_run_whole_and_every_event_carries_the_run_id(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main([*TINY, "--out", str(out)]) == 0
    first = json.loads((out / "status.json").read_text())["run"]
    (out / "plots" / "stale.png").write_bytes(b"old")
    (out / "old_notes.txt").write_text("an earlier run's file")
    assert main([*TINY, "--set", "apex_velocity=0.4", "--out", str(out), "--force"]) == 0
    assert not (out / "plots" / "stale.png").exists() and not (out / "old_notes.txt").exists()
    status = json.loads((out / "status.json").read_text())
    assert status["run"] != first and status["status"] == "done"
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events and {e["run"] for e in events} == {status["run"]}
    assert json.loads((out / "manifest.json").read_text())["run"] == status["run"]


def test_a_non_empty_directory_without_a_run_is_never_emptied(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    assert main([*TINY, "--out", str(out), "--force"]) == 4
    assert "holds no run" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "precious"


def test_every_output_is_written_with_ordinary_permissions_and_no_temporary_file_remains(tiny_walk: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    expected = 0o666 & ~umask
    files = [p for p in tiny_walk.rglob("*") if p.is_file()]
    assert {"manifest.json", "plan.json", "metrics.json", "log.npz", "status.json", "events.jsonl"} <= {
        p.name for p in files
    }
    assert all(stat.S_IMODE(p.stat().st_mode) == expected for p in files), {
        p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files
    }
    assert not [p for p in files if ".tmp" in p.name] and not (tiny_walk / PARTIAL_DIR).exists()


def test_a_walk_whose_planning_failed_has_every_metric_key_and_exits_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nope"
    # a 5 m/s apex between 0.45 m/s ones: the phase curves of steps 2 and 3 never meet
    code = main(["--preset", "flat", "--set", "n_steps=4", "--set", "steps[2].apex_velocity=5", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 3
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(METRIC_KEYS) <= set(metrics)
    assert metrics["failure"]["kind"] == "planner" and metrics["steps_planned"] is None
    assert json.loads((out / "status.json").read_text())["status"] == "failed"
    assert json.loads((out / "plan.json").read_text())["complete"] is False
    assert "None/None" not in printed and "no walk: " in printed


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--preset", "flat", "--set", "n_steps=1000000000"], "n_steps"),
        (["--preset", "flat", "--tail", "1e6"], "tail"),
        (["--preset", "flat", "--set", "dt=1e-7"], "dt"),
        (["--preset", "flat", "--set", "n_steps=100", "--set", "dt=2e-5"], "dt"),  # valid dt, 11 GiB of plan
        (["--preset", "flat", "--seed", "-1"], "seed"),
    ],
    ids=["steps", "tail", "dt_floor", "plan_size", "seed"],
)
def test_unbounded_or_invalid_requests_are_refused_at_once_with_exit_2(
    args: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "never"
    assert main([*args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert field in err and "expected" in err and "Traceback" not in err
    assert not out.exists()  # nothing was written


@pytest.mark.parametrize(
    ("args", "flags"),
    [
        (["--lateral-replan", "nan"], ["--lateral-replan"]),
        (["--sagittal-replan", "3"], ["--sagittal-replan"]),
        (["--retime", "60"], ["--retime"]),
        (["--retime", "2", "--sagittal-replan", "1"], ["--retime", "--sagittal-replan"]),
    ],
    ids=["lateral_nan", "sagittal_range", "retime_range", "exclusive"],
)
def test_a_controller_option_out_of_range_names_the_option_and_exits_2(
    args: list[str], flags: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "never"
    assert main(["--preset", "flat", *args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert all(f in err for f in flags) and "hint" in err and "Traceback" not in err
    assert not out.exists()


def test_the_plan_budget_names_dt_its_value_and_the_limit() -> None:
    spec = build_preset("flat", overrides={"n_steps": "2"})
    with pytest.raises(PlanTooLarge, match=r"dt: expected a sampling period >= .* limit") as info:
        planner.plan(spec, memory_limit=1e6)
    assert info.value.samples > 0 and info.value.estimate > info.value.limit == 1e6


def test_the_memory_estimates_cover_what_a_plan_and_a_walk_allocate() -> None:
    spec = build_preset("flat", overrides={"n_steps": "3"})
    tracemalloc.start()
    try:
        plan = planner.plan(spec)
        plan.to_json()
        _, plan_peak = tracemalloc.get_traced_memory()
        n = samples(plan.duration, plan.spec.dt)
        assert plan_peak <= n * PLAN_BYTES_PER_SAMPLE
        scene = build_scene(plan)
        tracemalloc.reset_peak()
        start, _ = tracemalloc.get_traced_memory()
        jt = solve_plan(scene.model, plan, q_start=scene.data.qpos)
        WholeBodyController(scene.model, plan, jt)
        ticks = len(plan.trajectory.t)
        TickLog(ticks, plan)
        _, walk_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert walk_peak - start + plan_peak <= walk_bytes(n, ticks)


@pytest.mark.parametrize("command", ["planner", "walk"])
def test_a_spec_that_is_not_utf8_is_one_clear_line_and_exit_2(command: str, tmp_path: Path) -> None:
    spec = tmp_path / "latin1.toml"
    spec.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    args = ["-m", "planner", "plan", str(spec), "--out", str(tmp_path / "p.json")]
    if command == "walk":
        args = ["-m", "experiments.walk", "--spec", str(spec), "--out", str(tmp_path / "w")]
    proc = _cli(args, tmp_path)
    assert proc.returncode == 2
    assert "UTF-8" in proc.stderr and "0xe9" in proc.stderr and "Traceback" not in proc.stderr


def test_a_negative_seed_of_a_preset_is_exit_2_without_traceback(tmp_path: Path) -> None:
    proc = _cli(["-m", "planner", "preset", "flat", "--seed", "-1", "--out", str(tmp_path / "x.toml")], tmp_path)
    assert proc.returncode == 2 and "--seed" in proc.stderr and "Traceback" not in proc.stderr


def test_a_mistyped_preset_parameter_suggests_it_and_lists_the_parameters() -> None:
    with pytest.raises(planner.SpecError) as info:
        build_preset("flat", overrides={"apex_velcity": "0.5"})
    (problem,) = info.value.problems
    assert "did you mean 'apex_velocity'?" in problem.hint and "step_length, apex_velocity" in problem.hint


def test_setting_a_step_to_a_number_names_that_one_problem() -> None:
    with pytest.raises(planner.SpecError) as info:
        build_preset("flat", overrides={"steps[3]": "5"})
    (problem,) = info.value.problems
    assert problem.path == "steps[3]" and "a table" in problem.expected


@pytest.mark.parametrize("amplitude", [0.01, 0.02, MAX_NOISE])
def test_every_accepted_noise_level_starts_cleanly_on_every_seed(amplitude: float) -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2"}))
    for seed in range(5):  # the walk's own noise stream
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(NOISE_STREAM,)))
        scene = build_scene(plan, noise=HeightNoise(amplitude, 0.1), rng=rng)
        data = scene.data
        depth = -min(data.contact[i].dist for i in range(data.ncon))
        assert depth == pytest.approx(REST_PENETRATION, abs=5e-6), (seed, depth)


def test_the_log_parts_grow_linearly_and_load_back_whole(tmp_path: Path) -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2"}))
    log = TickLog(20_000, plan)
    rng = np.random.default_rng(0)
    sizes = []
    for _ in range(10):  # ten flushes of 2000 rows
        for _ in range(2000):
            i = log.n
            for a in log.arrays.values():
                a[i] = rng.random(a.shape[1:]) if a.dtype.kind == "f" else 1
            log.n += 1
        sizes.append(log.flush(tmp_path))
    arrays = log.view()
    whole = sum(a.nbytes for a in arrays.values())
    assert log.bytes_written < 1.05 * whole  # each row written once (a whole rewrite per flush: 5.5x)
    assert max(sizes) < 1.2 * min(sizes)
    partial = load_log(tmp_path)
    assert partial is not None and all(np.array_equal(partial[k], arrays[k]) for k in arrays)
    finish_log(tmp_path, arrays)
    assert not (tmp_path / PARTIAL_DIR).exists()
    full = load_log(tmp_path)
    assert full is not None and all(np.array_equal(full[k], arrays[k]) for k in arrays)


def _wait_for(predicate, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.1)


def test_an_interrupted_walk_records_its_wall_time_and_real_time_factor(tmp_path: Path) -> None:
    out = tmp_path / "cut"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments.walk", "--preset", "flat", "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    _wait_for((out / PARTIAL_DIR).exists, 120)  # simulating: the first log part is written
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    status = json.loads((out / "status.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    assert status["status"] == "interrupted" and status["failure"] is None and metrics["failure"] is None
    assert metrics["interrupted"] == "SIGINT" and metrics["wall_time"] > 0 and metrics["real_time_factor"] > 0
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[-1]["event"] == "interrupted" and events[-1]["time"] >= 2.0


def test_one_ctrl_c_stops_the_report_no_queued_walk_starts_and_no_report_is_written(tmp_path: Path) -> None:
    out = tmp_path / "report"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    args = ["--out", str(out), "--cases", "concave", "--seeds", "1", "--jobs", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments.report", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    first = out / "runs" / "concave-ds0-s0"
    _wait_for((first / PARTIAL_DIR).exists, 120)  # the first walk is simulating
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=90)
    assert proc.returncode == 130 and "Traceback" not in err and "no report written" in err
    assert json.loads((first / "status.json").read_text())["status"] == "interrupted"
    assert not (out / "runs" / "concave-ds0.25-s0").exists() and not (out / "runs" / "concave-ds0.5-s0").exists()
    assert not (out / "report.md").exists()


def test_a_walk_is_bitwise_deterministic(tmp_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        config = WalkConfig(
            out=tmp_path / name, episode=EpisodeConfig(preset="flat", overrides={"n_steps": "3"}), progress=False
        )
        result = run_walk(config)
        assert result.status == "done"
        runs.append((load_log(tmp_path / name), result.metrics, result.config_hash))
    (log_a, m_a, h_a), (log_b, m_b, h_b) = runs
    assert h_a == h_b == resolve(config.episode).hash
    assert log_a is not None and log_b is not None and log_a.keys() == log_b.keys()
    for k in log_a.keys() - TIMING:
        assert np.array_equal(log_a[k], log_b[k], equal_nan=True), k
    assert {k: v for k, v in m_a.items() if k not in WALL} == {k: v for k, v in m_b.items() if k not in WALL}


def test_the_code_digest_follows_the_source_and_not_the_docs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    from experiments import config

    for package in config.CODE_PACKAGES:
        shutil.copytree(REPO / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__", "*.xml"))
    monkeypatch.setattr(config, "_REPO", tmp_path)
    config.code_digest.cache_clear()
    try:
        before = config.code_digest()
        (tmp_path / "models" / "README.md").write_text("edited docs")
        config.code_digest.cache_clear()
        assert config.code_digest() == before
        spec = tmp_path / "planner" / "spec.py"
        spec.write_text(spec.read_text() + "\n# a change\n")
        config.code_digest.cache_clear()
        assert config.code_digest() != before
    finally:
        config.code_digest.cache_clear()


def test_the_second_biped_walks_from_the_command_line(tmp_path: Path) -> None:
    out = tmp_path / "small"
    assert main([*TINY, "--robot", str(REPO / "models" / "biped_160"), "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["robot"]["name"] == "biped_160" and manifest["robot_mass"] == pytest.approx(55.0)
    assert manifest["body"]["leg_length"] == pytest.approx(0.848)
    # the preset was fitted to it: 0.3 m steps scaled by 0.848 / 0.97
    steps = manifest["config"]["spec"]["steps"]
    assert steps[1]["x"] - steps[0]["x"] == pytest.approx(0.3 * 0.848 / 0.97)


def test_a_robot_breaking_the_contract_is_refused_with_exit_2(tmp_path: Path, capsys) -> None:
    import shutil

    robot = tmp_path / "robot"
    shutil.copytree(REPO / "models" / "biped", robot)
    xml = robot / "biped.xml"
    xml.write_text(xml.read_text().replace('body name="torso"', 'body name="chest"'))
    assert main([*TINY, "--robot", str(robot), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "torso" in err and "chest" in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def test_the_planner_cli_writes_ordinary_permissions(tmp_path: Path) -> None:
    from planner.cli import main as planner_main

    umask = os.umask(0)
    os.umask(umask)
    spec, plan = tmp_path / "flat.toml", tmp_path / "plan.json"
    assert planner_main(["preset", "flat", "--set", "n_steps=2", "--out", str(spec)]) == 0
    assert planner_main(["plan", str(spec), "--out", str(plan)]) == 0
    for path in (spec, plan):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flat.toml", "plan.json"]
