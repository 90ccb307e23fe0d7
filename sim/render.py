"""Offscreen rendering of a scene with the plan drawn in, and mp4 videos that survive a failing run.

Headless by default: ``import sim`` sets ``MUJOCO_GL=egl`` when there is no display (MuJoCo picks
its OpenGL backend when ``mujoco`` is first imported, so this only works if ``sim`` comes first).

- :class:`SceneRenderer` renders RGB frames from a camera that tracks the robot's pelvis, with the
  planned footholds (thin boxes the size of the robot's sole, coloured per foot) and the planned CoM path
  (a polyline of capsules) added to MuJoCo's scene as extra geoms. Shadows and reflections are off
  by default (about 3x faster on a software renderer).
- :class:`VideoWriter` writes mp4 (H.264 through imageio-ffmpeg) to ``<name>.partial.mp4`` and
  renames it to ``<name>.mp4`` on a clean exit; if the run raises, the partial file is finalised
  (playable) and kept under its ``.partial.mp4`` name, and the exception propagates.
- :class:`Recorder` ties the two to simulation time (a frame every ``1 / fps`` seconds).

After editing ``model.hfield_data`` call :meth:`SceneRenderer.upload_heightfield`: the renderer
keeps its own copy of the mesh on the GPU.
"""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from planner.side import Side
from sim.errors import RenderError, describe
from sim.scene import Scene

FOOTHOLD_THICKNESS = 0.004  # [m] of the foothold markers (the sole's rectangle, a thin box)
COM_PATH_RADIUS = 0.01  # [m]
COM_PATH_POINTS = 200  # the CoM path is drawn as this many segments at most
FOOT_RGBA: dict[Side, tuple[float, float, float, float]] = {
    Side.LEFT: (0.2, 0.5, 1.0, 0.7),
    Side.RIGHT: (1.0, 0.4, 0.2, 0.7),
}
COM_RGBA = (1.0, 0.9, 0.1, 0.9)


@dataclass(frozen=True)
class RenderConfig:
    """Camera and quality settings.

    Attributes:
        width, height: frame size in pixels (even numbers; at most the model's offscreen buffer).
        distance: camera distance from the pelvis, in [m].
        azimuth: camera azimuth about the world z axis, in [rad] (0 looks along +x).
        elevation: camera elevation, in [rad] (negative looks down).
        shadows, reflections: MuJoCo's render flags (off: about 3x faster on llvmpipe).
        markers: draw the planned footholds and CoM path.
    """

    width: int = 640
    height: int = 480
    distance: float = 3.0
    azimuth: float = math.radians(150.0)
    elevation: float = math.radians(-15.0)
    shadows: bool = False
    reflections: bool = False
    markers: bool = True


def gl_backend() -> str:
    """The OpenGL backend MuJoCo loaded (``"egl"``, ``"osmesa"``, ``"glfw"``, ...)."""
    context = getattr(mujoco, "GLContext", None)
    return "none" if context is None else str(context.__module__).rsplit(".", 1)[-1]


def render_unavailable() -> str | None:
    """Why offscreen rendering cannot work in this process, or ``None`` when it may."""
    backend = gl_backend()
    if backend == "none":
        return f"MuJoCo has no OpenGL backend (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r})"
    if backend == "glfw" and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        return (
            "MuJoCo loaded the GLFW backend without a display: mujoco was imported before sim with "
            "MUJOCO_GL unset; import sim first or set MUJOCO_GL=egl"
        )
    return None


class SceneRenderer:
    """Offscreen renderer of one scene.

    Args:
        scene: the scene to render (its plan provides the markers).
        config: camera and quality settings.

    Raises:
        RenderError: when no OpenGL context can be created or the size exceeds the buffer.
    """

    def __init__(self, scene: Scene, config: RenderConfig | None = None):
        self.scene = scene
        self.config = cfg = config or RenderConfig()
        reason = render_unavailable()
        if reason is not None:
            raise RenderError(describe("offscreen rendering", gl_backend(), "a working GL backend", reason))
        try:
            self._renderer = mujoco.Renderer(scene.model, height=cfg.height, width=cfg.width)
        except Exception as e:  # MuJoCo raises ValueError, ImportError, AttributeError or FatalError here
            raise RenderError(
                describe(
                    "offscreen renderer",
                    f"{type(e).__name__}: {e}",
                    "an OpenGL context",
                    f"backend {gl_backend()}; frame size must fit visual/global offwidth x offheight",
                )
            ) from e
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = cfg.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = cfg.reflections
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = scene.robot.root_body
        self.camera.distance = cfg.distance
        self.camera.azimuth = math.degrees(cfg.azimuth)  # MuJoCo's camera angles are in degrees
        self.camera.elevation = math.degrees(cfg.elevation)
        self._markers = _markers(scene) if cfg.markers else []

    def render(self, data: mujoco.MjData | None = None) -> NDArray[np.uint8]:
        """An RGB frame (height, width, 3) of ``data`` (default: the scene's), a fresh array."""
        r = self._renderer
        r.update_scene(self.scene.data if data is None else data, camera=self.camera)
        scn = r.scene
        for kind, size, pos, mat, rgba in self._markers:
            if scn.ngeom >= scn.maxgeom:
                break
            geom = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(geom, kind, size, pos, mat, rgba)
            geom.size[:] = size  # mjv_initGeom rewrites a capsule's half-length from its radius
            scn.ngeom += 1
        return np.array(r.render(), copy=True)

    def upload_heightfield(self) -> None:
        """Re-upload the terrain mesh after ``model.hfield_data`` was edited.

        Uses the classic renderer's GL context and MjrContext, which mujoco 4.0.1 keeps in private
        attributes (``_gl_context``, ``_mjr_context``).
        """
        if self.scene.hfield < 0:
            raise RenderError(describe("scene heightfield", "none (exact terrain solids)", "a heightfield scene"))
        context = getattr(self._renderer, "_gl_context", None)
        mjr = getattr(self._renderer, "_mjr_context", None)
        if mjr is None:
            raise RenderError(describe("renderer MjrContext", None, "mujoco.Renderer._mjr_context", "mujoco changed"))
        if context is not None:
            context.make_current()
        mujoco.mjr_uploadHField(self.scene.model, mjr, self.scene.hfield)

    def close(self) -> None:
        """Free the GL resources."""
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _markers(scene: Scene) -> list[tuple[int, NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]]:
    """(type, size, pos, mat, rgba) of the foothold boxes and the CoM path capsules."""
    out = []
    mat = np.zeros(9)
    for f in scene.plan.footholds:
        sole = scene.robot.feet[f.foot].sole
        half = np.array([sole.length / 2, sole.width / 2, FOOTHOLD_THICKNESS / 2])
        mujoco.mju_quat2Mat(mat, np.asarray(f.quat, dtype=float))
        normal = mat.reshape(3, 3)[:, 2]
        pos = np.asarray(f.position, dtype=float) + half[2] * normal
        rgba = np.array(FOOT_RGBA[f.foot], dtype=np.float32)
        out.append((int(mujoco.mjtGeom.mjGEOM_BOX), half, pos, mat.copy(), rgba))
    trajectory = scene.plan.trajectory
    if trajectory is not None and len(trajectory.com) > 1:
        step = max(1, len(trajectory.com) // COM_PATH_POINTS)
        points = np.asarray(trajectory.com)[::step]
        geom = mujoco.MjvGeom()
        for a, b in itertools.pairwise(points):
            length = float(np.linalg.norm(b - a))
            if length < 1e-9:  # noqa: PLR2004
                continue
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                np.zeros(4, np.float32),
            )
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, COM_PATH_RADIUS, a, b)
            out.append(
                (
                    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                    np.array(geom.size),
                    np.array(geom.pos),
                    np.array(geom.mat).ravel(),
                    np.array(COM_RGBA, dtype=np.float32),
                )
            )
    return out


class VideoWriter:
    """An mp4 file written frame by frame, finalised even when the run raises.

    Args:
        path: the video's final path (``.mp4``).
        fps: frames per second of the video.
        quality: imageio's quality (0-10).
    """

    def __init__(self, path: str | os.PathLike[str], fps: float = 30.0, quality: float = 7.0):
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.stem + ".partial" + (self.path.suffix or ".mp4"))
        self.fps = fps
        self.quality = quality
        self.frames = 0
        self.failed = False
        self._writer: Any = None

    def __enter__(self) -> VideoWriter:
        import imageio  # noqa: PLC0415  (heavy; only needed for videos)

        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._writer = imageio.get_writer(
                str(self.partial_path),
                fps=self.fps,
                codec="libx264",
                quality=self.quality,
                pixelformat="yuv420p",
                macro_block_size=1,
            )
        except Exception as e:  # imageio raises many types when ffmpeg is missing or the path is bad
            raise RenderError(describe("video writer", str(self.partial_path), "a writable mp4", str(e))) from e
        return self

    def append(self, frame: NDArray[np.uint8]) -> None:
        """Add one RGB frame (height, width, 3)."""
        if self._writer is None:
            raise RenderError(describe("VideoWriter.append", "a closed writer", "use it inside a with block"))
        self._writer.append_data(frame)
        self.frames += 1

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()
        if exc_type is None:
            os.replace(self.partial_path, self.path)
        else:
            self.failed = True  # the partial video stays at partial_path, playable


class Recorder:
    """Render a scene at a fixed video rate while it is simulated.

    Use as a context manager; call :meth:`capture` after every step (frames are taken when the
    simulation time reaches the next frame time).

    Args:
        scene: the scene.
        path: the mp4 to write.
        fps: video frame rate, in [1/s] of simulation time.
        config: renderer settings.
    """

    def __init__(
        self, scene: Scene, path: str | os.PathLike[str], fps: float = 30.0, config: RenderConfig | None = None
    ):
        if not (math.isfinite(fps) and fps > 0):
            raise RenderError(describe("Recorder fps", fps, "a finite number > 0"))
        self.scene = scene
        self.period = 1.0 / fps
        self.writer = VideoWriter(path, fps=fps)
        self._config = config
        self._renderer: SceneRenderer | None = None
        self._next = 0.0

    def __enter__(self) -> Recorder:
        self._renderer = SceneRenderer(self.scene, self._config)
        try:
            self.writer.__enter__()
        except BaseException:
            self._renderer.close()
            raise
        self._next = float(self.scene.data.time)
        return self

    def capture(self, data: mujoco.MjData | None = None) -> bool:
        """Render and append a frame if one is due; returns whether it did."""
        d = self.scene.data if data is None else data
        if self._renderer is None or d.time + 1e-12 < self._next:
            return False
        self.writer.append(self._renderer.render(d))
        self._next += self.period
        return True

    def upload_heightfield(self) -> None:
        """See :meth:`SceneRenderer.upload_heightfield`."""
        if self._renderer is not None:
            self._renderer.upload_heightfield()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            self.writer.__exit__(exc_type, exc, tb)
        finally:
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
