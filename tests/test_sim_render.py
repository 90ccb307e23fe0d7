"""Offscreen rendering, markers, heightfield re-upload and videos that survive a failing run."""

import os
import subprocess
import sys
from pathlib import Path

import imageio
import numpy as np
import pytest

import planner
from planner.presets import build_preset
from sim.render import Recorder, RenderConfig, SceneRenderer, VideoWriter, render_unavailable
from sim.scene import build_scene

SMALL = RenderConfig(width=160, height=120)
REPO = Path(__file__).resolve().parent.parent

REQUIRE_GL = ("CI", "FOOTPLACE_REQUIRE_GL")  # where rendering must work (.ci/run sets CI=1)


@pytest.fixture
def gl() -> None:
    """Skip a rendering test where offscreen GL is unavailable, but fail it in CI (which has EGL)."""
    reason = render_unavailable()
    if reason is None:
        return
    if any(os.environ.get(name) for name in REQUIRE_GL):
        pytest.fail(f"offscreen rendering is required here ({'/'.join(REQUIRE_GL)} set): {reason}")
    pytest.skip(f"offscreen rendering unavailable: {reason}")


needs_gl = pytest.mark.usefixtures("gl")


@pytest.fixture(scope="module")
def scene():
    return build_scene(planner.plan(build_preset("inclined")))


@needs_gl
def test_a_rendered_frame_is_not_blank(scene):
    with SceneRenderer(scene, SMALL) as renderer:
        frame = renderer.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0  # a blank or single-colour frame has ~0
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 100


@needs_gl
def test_the_planned_footholds_and_com_path_are_drawn(scene):
    with SceneRenderer(scene, SMALL) as plain, SceneRenderer(scene, RenderConfig(160, 120, markers=False)) as bare:
        with_markers, without = plain.render(), bare.render()
    changed = np.any(with_markers != without, axis=2)
    assert changed.mean() > 0.005
    yellow = (with_markers[..., 0] > 180) & (with_markers[..., 1] > 160) & (with_markers[..., 2] < 80)
    assert yellow.sum() > 20  # the CoM path


@needs_gl
def test_heightfield_edits_reach_the_renderer_after_upload():
    scene = build_scene(planner.plan(build_preset("inclined")), heightfield=True)
    model, hid = scene.model, scene.hfield
    adr, n = model.hfield_adr[hid], model.hfield_nrow[hid] * model.hfield_ncol[hid]
    saved = model.hfield_data[adr : adr + n].copy()
    try:
        with SceneRenderer(scene, SMALL) as renderer:
            before = renderer.render()
            model.hfield_data[adr : adr + n] = 0.0
            stale = renderer.render()
            renderer.upload_heightfield()
            fresh = renderer.render()
    finally:
        model.hfield_data[adr : adr + n] = saved
    assert np.array_equal(before, stale)  # MuJoCo keeps the old mesh on the GPU ...
    assert np.abs(fresh.astype(int) - before).mean() > 1.0  # ... until it is uploaded again


@needs_gl
def test_a_clean_run_writes_the_video_under_its_name(scene, tmp_path):
    path = tmp_path / "run.mp4"
    with Recorder(scene, path, fps=100, config=SMALL) as rec:
        for _ in range(5):
            rec.capture()
            scene.data.time += 0.01
    scene.reset()
    assert path.is_file() and not rec.writer.partial_path.exists()
    assert imageio.get_reader(str(path)).count_frames() == 5


@needs_gl
def test_a_failing_run_leaves_a_finalised_partial_video(scene, tmp_path):
    path = tmp_path / "run.mp4"
    with pytest.raises(RuntimeError, match="controller exploded"), VideoWriter(path, fps=10) as writer:
        with SceneRenderer(scene, SMALL) as renderer:
            for _ in range(3):
                writer.append(renderer.render())
        raise RuntimeError("controller exploded")
    assert writer.failed and not path.exists()
    assert imageio.get_reader(str(writer.partial_path)).count_frames() == 3


def test_importing_sim_selects_egl_when_there_is_no_display():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    code = "import os, sim, mujoco; print(os.environ['MUJOCO_GL'], mujoco.GLContext.__module__)"
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["egl", "mujoco.egl"]
    env["MUJOCO_GL"] = "disable"  # a user's choice is kept
    code = "import os, sim; print(os.environ['MUJOCO_GL'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "disable"
