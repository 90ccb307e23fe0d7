"""experiments: metrics from a log, a short closed-loop walk end to end, failures as results."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import planner
from controllers.qp_backend import SparseQP
from controllers.wbc import WBCConfig
from experiments import episode as episode_module
from experiments.config import EpisodeConfig
from experiments.metrics import METRIC_KEYS, Touchdown, compute_metrics, count_events
from experiments.walk import WalkConfig, main, run_walk
from experiments.walklog import load_log
from planner.presets import PresetParams, build_preset
from planner.side import Side


def test_count_events_counts_runs_of_true():
    assert count_events(np.array([0, 1, 1, 0, 1, 0, 0, 1], dtype=bool)) == 3
    assert count_events(np.array([1, 1], dtype=bool)) == 1
    assert count_events(np.zeros(5, dtype=bool)) == 0


def _synthetic_log(plan: planner.Plan) -> dict[str, np.ndarray]:
    tr = plan.trajectory
    n = len(tr.t)
    log: dict[str, np.ndarray] = {
        "t": tr.t.copy(),
        "com_plan": tr.com.copy(),
        "com_sim": tr.com + np.array([0.01, 0.0, 0.0]),
        "margins": np.tile(np.linspace(0.1, 1.0, 10), (n, 1)),
        "margins_all": np.tile(np.linspace(0.0, 1.0, 11), (n, 1)),
        "qp_margin_min": np.full(n, 0.3),
        "qp_ok": np.ones(n, dtype=bool),
        "qp_solve_time": np.full(n, 1e-4),
    }
    log["qp_ok"][[10, 11, 50]] = False
    for s in Side:
        p = s.value
        log[f"{p}_loaded"] = tr.feet[s].contact.copy()
        log[f"{p}_planned_contact"] = tr.feet[s].contact.copy()
        log[f"{p}_cop"] = tr.feet[s].position + np.array([0.02, 0.0, 0.0])
        log[f"{p}_slip_speed"] = np.zeros(n)
        log[f"{p}_slip_distance"] = np.zeros(n)
        log[f"{p}_skidding"] = np.zeros(n, dtype=bool)
        log[f"{p}_skid_distance"] = np.zeros(n)
        log[f"{p}_slipping"] = np.zeros(n, dtype=bool)
        log[f"{p}_friction_use"] = np.full(n, 0.5)
        log[f"{p}_net_friction_use"] = np.full(n, 0.4)
    log["left_slipping"][100:130] = True
    log["left_slipping"][400:420] = True
    log["left_slip_speed"][100:130] = 0.05
    # a touchdown skid: fast, but in the first ticks of a stance
    land = int(np.flatnonzero(np.diff(tr.feet[Side.RIGHT].contact.astype(int)) == 1)[0]) + 1
    log["right_skidding"][land : land + 5] = True
    log["right_slip_speed"][land : land + 5] = 0.2
    log["right_skid_distance"][land : land + 5] = np.linspace(0.0002, 0.0006, 5)
    return log


def test_metrics_of_a_synthetic_log_are_what_was_put_in():
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "3"}))
    log = _synthetic_log(plan)
    hold = plan.footholds[2]
    td = [
        Touchdown(
            2,
            hold.foot,
            hold.land_time,
            hold.land_time + 0.01,
            hold.position,
            (hold.position[0] + 0.003, hold.position[1] - 0.004, hold.position[2]),
        )
    ]
    m = compute_metrics(plan, log, td, [], fell=False, failure=None, wall_time=2.0)
    assert set(METRIC_KEYS) <= set(m)
    assert m["com_error_rms"] == pytest.approx(0.01) and m["com_error_max"] == pytest.approx(0.01)
    assert m["landing_error_max"] == pytest.approx(0.005)
    assert m["slip_events"] == 2 and m["slip_max_speed"] == pytest.approx(0.05)  # the skid is not slip
    assert m["touchdown_skid_max_speed"] == pytest.approx(0.2)
    assert m["touchdown_skid_max_distance"] == pytest.approx(0.0006)
    assert m["friction_margin_min"] == pytest.approx(0.1)
    assert m["friction_margin_min_all_contacts"] == pytest.approx(0.0)
    assert m["friction_margin_p05"] == pytest.approx(np.percentile(log["margins"], 5))  # over every contact sample
    assert m["qp_failures"] == 3 and m["qp_solve_time_median"] == pytest.approx(1e-4)
    assert m["cop_offset_max"] == pytest.approx(0.02)
    assert m["real_time_factor"] == pytest.approx(m["sim_time"] / 2.0)
    assert len(m["per_step"]) == 3 and m["per_step"][1]["landing_error"] == pytest.approx(0.005)
    assert m["per_step"][1]["peak_friction_use"] == pytest.approx(0.4)


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("walk") / "flat"
    code = main(
        [
            "--preset",
            "flat",
            "--out",
            str(out),
            "--no-progress",
            *[f"--set={k}={v}" for k, v in {"n_steps": "4"}.items()],
        ]
    )
    assert code == 0
    return out


def test_a_short_walk_writes_every_record(short_walk: Path):
    for name in ("manifest.json", "plan.json", "metrics.json", "log.npz", "status.json", "events.jsonl"):
        assert (short_walk / name).is_file(), name
    assert sorted(p.name for p in (short_walk / "plots").glob("*.png")) == [
        "com.png",
        "contact.png",
        "feet.png",
        "phase.png",
    ]
    status = json.loads((short_walk / "status.json").read_text())
    assert status["status"] == "done"
    manifest = json.loads((short_walk / "manifest.json").read_text())
    assert manifest["packages"]["mujoco"] and manifest["git"]["commit"] and manifest["seed"] == 0
    assert manifest["mujoco_options"]["cone"] == "mjCONE_ELLIPTIC"
    assert manifest["config"]["spec"]["steps"][0]["y"] == -PresetParams().step_width / 2
    metrics = json.loads((short_walk / "metrics.json").read_text())
    assert set(METRIC_KEYS) <= set(metrics)
    log = np.load(short_walk / "log.npz")
    assert len(log["t"]) == len(log["com_sim"]) > 1000
    events = [json.loads(line) for line in (short_walk / "events.jsonl").read_text().splitlines()]
    assert any("touchdown" in e.get("text", "") for e in events)


def test_a_short_flat_walk_meets_the_tracking_targets(short_walk: Path):
    m = json.loads((short_walk / "metrics.json").read_text())
    assert m["fell"] is False and m["failure"] is None
    assert m["steps_completed"] == m["steps_planned"] == 4
    assert m["com_error_rms"] <= 0.03 and m["com_error_max"] <= 0.06
    assert m["landing_error_max"] <= 0.02
    assert m["qp_failures"] == 0 and m["slip_events"] == 0
    assert m["friction_margin_p05"] >= 0.2


class _FailingAfter(SparseQP):
    """OSQP that reports failure on every solve after ``t_fail`` ticks."""

    def __init__(self, *args: object, fail_after: int, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.fail_after = fail_after
        self.calls = 0

    def solve(self, *args: object, **kwargs: object):  # type: ignore[override]
        self.calls += 1
        result = super().solve(*args, **kwargs)
        if self.calls <= self.fail_after:
            return result
        return replace(result, status="maximum iterations reached", status_val=-2, success=False, x=None, y=None)


def test_a_controller_failure_mid_walk_is_a_failed_run_with_partial_records(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    real = episode_module.WholeBodyController

    def failing(model, plan, jt, config=None, friction=None, robot=None):
        config = replace(config or WBCConfig(), qp_fallback=0)  # held: the fallback would solve the ticks again
        probe = real(model, plan, jt, config, friction=friction, robot=robot)
        qp = _FailingAfter(probe.p_mask, probe.a_mask, probe.config.qp, fail_after=1500)
        return real(model, plan, jt, config, friction=friction, solver=qp, robot=robot)

    monkeypatch.setattr(episode_module, "WholeBodyController", failing)
    out = tmp_path / "fail"
    result = run_walk(
        WalkConfig(out=out, episode=EpisodeConfig(preset="flat", overrides={"n_steps": "4"}), progress=False)
    )
    assert result.status == "failed"
    m = result.metrics
    assert m["failure"]["kind"] == "controller" and m["failure"]["message"].startswith("controller failure")
    assert m["failure"]["quantity"] == "qp" and m["failure"]["time"] > 1.4 and m["qp_failures"] >= 1
    assert m["steps_completed"] < m["steps_planned"]
    assert json.loads((out / "status.json").read_text())["status"] == "failed"
    assert (out / "log.npz").is_file()
    events = [json.loads(line)["event"] for line in (out / "events.jsonl").read_text().splitlines()]
    assert "qp_failure" in events and "controller_failure" in events


def test_a_plan_needing_more_friction_than_the_terrain_has_slips_and_then_falls(tmp_path: Path):
    # the flat walk needs mu ~ 0.24 in its multi-contact phases (python -m planner check); on
    # mu = 0.1 a foot slips (a slip event), the robot falls, and the run is a failure that says so
    result = run_walk(
        WalkConfig(
            out=tmp_path / "ice",
            episode=EpisodeConfig(preset="flat", overrides={"n_steps": "4", "friction": "0.1"}),
            progress=False,
        )
    )
    m = result.metrics
    assert result.status == "failed" and m["failure"]["kind"] == "fell" and m["fell"] is True
    assert m["slip_events"] >= 1
    slipping = [e for e in (tmp_path / "ice" / "events.jsonl").read_text().splitlines() if '"fell"' in e]
    assert slipping, "the fall is in the event log"
    log = load_log(tmp_path / "ice")
    first_slip = min(
        float(log["t"][np.argmax(log[f"{s}_slipping"])]) for s in ("left", "right") if log[f"{s}_slipping"].any()
    )
    assert first_slip < m["failure"]["time"]  # it slipped first


def test_bad_arguments_exit_2_without_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["--preset", "moon", "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    assert "one of flat" in capsys.readouterr().err
    assert main(["--preset", "flat", "--set", "n_steps=zero", "--out", str(tmp_path / "y"), "--no-progress"]) == 2


def test_metrics_json_has_no_nan(short_walk: Path):
    text = (short_walk / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in json.loads(text).values())


def test_an_internal_error_is_a_failed_run_with_its_traceback_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("injected bug")

    monkeypatch.setattr(episode_module, "solve_plan", broken)
    result = run_walk(
        WalkConfig(
            out=tmp_path / "bug", episode=EpisodeConfig(preset="flat", overrides={"n_steps": "3"}), progress=False
        )
    )
    failure = result.metrics["failure"]
    assert result.status == "failed" and failure["kind"] == "internal"
    assert failure["message"].startswith("RuntimeError: injected bug") and result.exit_code == 70
    assert "injected bug" in (tmp_path / "bug" / "traceback.txt").read_text()
    assert json.loads((tmp_path / "bug" / "status.json").read_text())["status"] == "failed"


def test_the_qp_fallback_is_the_default_and_no_qp_fallback_holds_instead() -> None:
    from experiments.walk import build_parser, controller_from_args

    parser = build_parser()
    base = ["--preset", "flat", "--out", "x"]
    assert WBCConfig().qp_fallback == 1
    assert controller_from_args(parser.parse_args(base)).qp_fallback == 1
    assert controller_from_args(parser.parse_args([*base, "--qp-fallback"])).qp_fallback == 1
    assert controller_from_args(parser.parse_args([*base, "--no-qp-fallback"])).qp_fallback == 0
