"""Perturbations (experiments.perturbations, sim.perturb): each is validated, recorded in the run
hash, and changes the physics."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

import planner
from experiments.config import EpisodeConfig, WalkConfig, resolve
from experiments.episode import EpisodeResult, run_episode
from experiments.errors import ConfigError
from experiments.perturbations import Perturbations, PushSpec, parse_push, parse_push_phase, push_times, single_support
from experiments.walk import main, run_walk
from planner.presets import build_preset
from sim.perturb import (
    VELOCITY_NOISE_GAIN,
    ControllerView,
    DelayLine,
    ModelError,
    Push,
    PushForces,
    SensorNoise,
    plant_model,
    robot_bodies,
)
from sim.scene import build_scene

FLAT3 = {"n_steps": "3"}


def _episode(**perturbations: object) -> EpisodeResult:
    return run_episode(EpisodeConfig(preset="flat", overrides=FLAT3, perturbations=Perturbations(**perturbations)))


@pytest.fixture(scope="module")
def nominal() -> EpisodeResult:
    r = _episode()
    assert r.survived
    return r


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return build_scene(planner.plan(build_preset("flat", overrides={"n_steps": "2"})))


# ------------------------------------------------------------------ parsing and validation


@pytest.mark.parametrize(
    ("text", "needle"),
    [("1.0:0.3", "T:DVX:DVY"), ("a:0:0", "numbers"), ("1:9:0", "push dv[0]"), ("-1:0:0", "push time")],
)
def test_a_bad_push_is_refused_with_its_field(text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        parse_push(text)


def test_a_push_phase_needs_an_integer_step_and_a_fraction_in_0_1() -> None:
    assert parse_push_phase("2:0.25:0.1:-0.2") == PushSpec((0.1, -0.2), step=2, fraction=0.25)
    with pytest.raises(ConfigError, match="integer"):
        parse_push_phase("1.5:0.5:0:0")
    with pytest.raises(ConfigError, match="push fraction"):
        parse_push_phase("1:1.5:0:0")


@pytest.mark.parametrize(
    ("field", "value"),
    [("mass_error", 0.9), ("com_offset", 0.5), ("torque_scale", 0.0), ("sensor_noise", -0.1), ("delay", 1.5)],
)
def test_an_out_of_range_perturbation_names_its_field(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        Perturbations(**{field: value})  # type: ignore[arg-type]


def test_the_walk_cli_refuses_a_bad_perturbation_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--preset", "flat", "--out", str(tmp_path / "a"), "--mass-error", "3"]) == 2
    err = capsys.readouterr().err
    assert "mass_error" in err and "Traceback" not in err and not (tmp_path / "a").exists()
    # a push on a step the plan does not have: refused before the run directory is made
    code = main(["--preset", "flat", "--set", "n_steps=2", "--out", str(tmp_path / "b"), "--push-phase", "7:0.5:0:0.1"])
    assert code == 2 and "push step" in capsys.readouterr().err and not (tmp_path / "b").exists()


def test_every_perturbation_is_in_the_run_hash() -> None:
    base = EpisodeConfig(preset="flat", overrides=FLAT3)
    hashes = {resolve(base).hash}
    variants = [
        Perturbations(pushes=(PushSpec((0.0, 0.1), time=1.0),)),
        Perturbations(pushes=(PushSpec((0.0, 0.1), step=1, fraction=0.5),)),
        Perturbations(mass_error=0.1),
        Perturbations(com_offset=0.02),
        Perturbations(torque_scale=0.9),
        Perturbations(sensor_noise=0.001),
        Perturbations(delay=1),
        Perturbations(terrain_noise=0.002),
        Perturbations(terrain_noise=0.002, terrain_correlation=0.05),
    ]
    for p in variants:
        hashes.add(resolve(EpisodeConfig(preset="flat", overrides=FLAT3, perturbations=p)).hash)
    assert len(hashes) == len(variants) + 1


def test_a_push_phase_falls_inside_the_steps_single_support() -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "4"}))
    tr = plan.trajectory
    assert tr is not None
    for step in range(1, 4):
        start, end = single_support(plan, step)
        assert end > start
        for (push,) in (push_times(plan, [PushSpec((0.1, 0.0), step=step, fraction=f)]) for f in (0.01, 0.5, 0.99)):
            k = round(push.time / tr.dt)
            in_contact = [bool(tr.feet[s].contact[k]) for s in tr.feet]
            assert sum(in_contact) == 1, (step, push.time)
    with pytest.raises(ConfigError, match="push step"):
        single_support(plan, 9)


# ------------------------------------------------------------------ the physics of each


def test_a_push_changes_the_whole_robots_velocity_by_dv(scene) -> None:  # type: ignore[no-untyped-def]
    # in the air with gravity off, nothing but the push acts on the robot's momentum
    model = plant_model(scene.model, scene.robot.torso_body, ModelError())
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    data.qpos[:] = scene.data.qpos
    data.qpos[2] += 1.0
    bodies = robot_bodies(model, scene.robot.torso_body)
    mass = model.body_mass[bodies].sum()
    forces = PushForces(model, scene.robot.torso_body, (Push(0.005, (0.3, -0.2)),))

    def momentum() -> np.ndarray:
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        root = model.body_rootid[scene.robot.torso_body]
        return np.array(data.subtree_linvel[root]) * mass

    before = momentum()
    for _ in range(40):
        forces.apply(data)
        mujoco.mj_step(model, data)
    assert np.allclose((momentum() - before) / mass, [0.3, -0.2, 0.0], atol=1e-9)
    assert not data.xfrc_applied.any()  # switched off after its 10 ticks


def test_the_model_error_changes_the_plant_and_not_the_controllers_model(scene) -> None:  # type: ignore[no-untyped-def]
    nominal = scene.model
    before = (nominal.body_mass.copy(), nominal.actuator_ctrlrange.copy())
    plant = plant_model(nominal, scene.robot.torso_body, ModelError(0.1, 0.02, 0.5))
    bodies = robot_bodies(nominal, scene.robot.torso_body)
    assert np.allclose(plant.body_mass[bodies], 1.1 * nominal.body_mass[bodies])
    assert np.allclose(plant.body_inertia[bodies], 1.1 * nominal.body_inertia[bodies])
    assert plant.body_mass[0] == nominal.body_mass[0]  # the world (the terrain) untouched
    t = scene.robot.torso_body
    assert plant.body_ipos[t, 0] == pytest.approx(nominal.body_ipos[t, 0] + 0.02)
    assert np.allclose(plant.actuator_ctrlrange, 0.5 * nominal.actuator_ctrlrange)
    assert np.array_equal(nominal.body_mass, before[0]) and np.array_equal(nominal.actuator_ctrlrange, before[1])


def test_sensor_noise_has_the_stated_size_and_leaves_the_base_position_exact(scene) -> None:  # type: ignore[no-untyped-def]
    sigma = 0.01
    view = ControllerView(scene.model, SensorNoise(sigma, np.random.default_rng(0)))
    true = scene.data
    joint, rate, base = [], [], []
    for _ in range(400):
        d = view.read(true)
        joint.append(d.qpos[7:] - true.qpos[7:])
        rate.append(d.qvel - true.qvel)
        base.append(d.qpos[:3] - true.qpos[:3])
    assert np.std(joint) == pytest.approx(sigma, rel=0.05)
    assert np.std(rate) == pytest.approx(VELOCITY_NOISE_GAIN * sigma, rel=0.05)
    assert not np.any(base)


def test_the_delay_line_applies_each_command_k_ticks_later() -> None:
    line = DelayLine(2)
    out = [float(line(np.array([v]))[0]) for v in (1.0, 2.0, 3.0, 4.0)]
    assert out == [1.0, 1.0, 1.0, 2.0]  # the first command held for the first two ticks
    assert float(DelayLine(0)(np.array([5.0]))[0]) == 5.0


@pytest.mark.slow
def test_a_large_push_makes_a_walk_fall_that_survives_without_it(nominal: EpisodeResult) -> None:
    pushed = _episode(pushes=(PushSpec((0.0, 0.6), step=1, fraction=0.5),))
    assert pushed.metrics.fell is True and not pushed.survived
    assert pushed.failure is not None and pushed.failure.step in (1, 2)


@pytest.mark.slow
def test_weak_actuators_make_the_walk_fall(nominal: EpisodeResult) -> None:
    weak = _episode(torque_scale=0.3)
    assert weak.metrics.fell is True


@pytest.mark.slow
def test_large_sensor_noise_makes_the_walk_fall(nominal: EpisodeResult) -> None:
    assert _episode(sensor_noise=0.02).metrics.fell is True


@pytest.mark.slow
@pytest.mark.parametrize(
    ("field", "value", "factor"), [("mass_error", 0.4, 3.0), ("com_offset", 0.1, 5.0), ("delay", 10, 1.3)]
)
def test_model_error_and_delay_worsen_the_tracking(
    nominal: EpisodeResult, field: str, value: float, factor: float
) -> None:
    r = _episode(**{field: value})
    assert nominal.metrics.com_error_rms is not None and r.metrics.com_error_rms is not None
    assert r.metrics.com_error_rms > factor * nominal.metrics.com_error_rms, (
        r.metrics.com_error_rms,
        nominal.metrics.com_error_rms,
    )


def test_the_walks_manifest_records_its_perturbations(tmp_path: Path) -> None:
    episode = EpisodeConfig(
        preset="flat",
        overrides={"n_steps": "2"},
        tail=0.0,
        perturbations=Perturbations(pushes=(PushSpec((0.0, 0.05), time=0.5),), delay=1, sensor_noise=0.0005),
    )
    result = run_walk(WalkConfig(tmp_path / "w", episode, progress=False))
    manifest = json.loads((tmp_path / "w" / "manifest.json").read_text())
    recorded = manifest["config"]["walk"]["perturbations"]
    assert recorded["delay"] == 1 and recorded["sensor_noise"] == 0.0005
    assert recorded["pushes"] == [{"dv": [0.0, 0.05], "time": 0.5, "step": None, "fraction": None}]
    assert manifest["config"]["resolved"]["perturbations"] == recorded and result.config_hash == manifest["config_hash"]


@pytest.mark.slow
def test_terrain_noise_and_its_correlation_change_the_walk(nominal: EpisodeResult) -> None:
    rough = _episode(terrain_noise=0.005)
    smooth = _episode(terrain_noise=0.005, terrain_correlation=0.3)
    assert nominal.log is not None and rough.log is not None and smooth.log is not None
    n = min(len(nominal.log), len(rough.log), len(smooth.log))
    com = [r.log.arrays["com_sim"][:n] for r in (nominal, rough, smooth)]  # type: ignore[union-attr]
    assert not np.allclose(com[0], com[1], atol=1e-4) and not np.allclose(com[1], com[2], atol=1e-4)
    # the heightfield itself: the same seed, another length, other heights
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2"}))
    from sim.terrain import HeightNoise, rasterize

    fields = [
        rasterize(plan.terrain, noise=HeightNoise(0.005, length), rng=np.random.default_rng(0)).heights
        for length in (0.1, 0.3)
    ]
    assert fields[0].shape == fields[1].shape and not np.allclose(fields[0], fields[1])
    assert np.std(np.diff(fields[1], axis=0)) < np.std(np.diff(fields[0], axis=0))  # longer: smoother
