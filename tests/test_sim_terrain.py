"""The terrain as MuJoCo gets it against the planner's terrain function: the exact solids and the
heightfield (mj_ray, row order, normalisation, noise) and the riser check.
"""

import math

import mujoco
import numpy as np
import pytest

import planner
from models.robot import DEFAULT_ROBOT, load_robot
from planner.presets import build_preset, preset_names
from planner.side import Side
from planner.terrain import Board, Terrain
from sim.errors import RiserTooClose, TerrainError
from sim.scene import add_terrain
from sim.terrain import DEFAULT_CELL, HeightNoise, check_footholds, plan_bounds, rasterize, solids

SOLE_HALF_LENGTH = load_robot(DEFAULT_ROBOT).feet[Side.LEFT].sole.reach  # m, the biped's spheres' reach
RAY_TOP = 10.0  # m, rays start this high
FOOTHOLD_TOL = 2e-3  # m: the terrain MuJoCo gets is where the planner put each foothold
RASTER_TOL = 1e-5  # m: float32 rounding of the heightfield's normalised data (measured: under 1e-6)
EXACT_TOL = 1e-6  # m: the solids' tops are the boards' planes, to float32 rounding (MuJoCo stores mesh vertices as
# float32: a relative 6e-8, 3e-7 m at the 5 m of the longest preset)


def _model(heightfield, friction=1.0):
    spec = mujoco.MjSpec()
    add_terrain(spec, heightfield, friction)
    return spec.compile()


def _ray(model, data, x, y):
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(model, data, np.array([x, y, RAY_TOP]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    return RAY_TOP - dist if dist >= 0 else math.nan


def _edge_distance(board, x, y):
    """Distance from (x, y) to the boundary of a board's rectangle (inside or outside)."""
    dx = max(board.x_min - x, 0.0, x - board.x_max)
    dy = max(board.y_min - y, 0.0, y - board.y_max)
    if dx or dy:
        return math.hypot(dx, dy)
    return min(x - board.x_min, board.x_max - x, y - board.y_min, board.y_max - y)


def _plan(name):
    return planner.plan(build_preset(name))


@pytest.mark.parametrize("name", preset_names())
def test_mj_ray_at_random_points_of_each_preset_matches_the_terrain_function(name, rng):
    plan = _plan(name)
    terrain = plan.terrain
    hf = rasterize(terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH))
    model = _model(hf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    x0, x1, y0, y1 = terrain.bounds()
    cell = hf.cell
    checked = 0
    for x, y in zip(rng.uniform(x0, x1, 400), rng.uniform(y0, y1, 400), strict=True):
        # the raster is exact where every vertex of the point's cell lies on the point's board:
        # more than a cell from the edges of every board
        if min(_edge_distance(b, x, y) for b in terrain.boards) <= cell * 1.001:
            continue
        error = abs(_ray(model, data, x, y) - terrain.height_at(x, y))
        assert error < RASTER_TOL, (x, y, error)
        checked += 1
    assert checked > 250


def _solid_model(plan):
    spec = mujoco.MjSpec()
    add_terrain(spec, solids(plan.terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH)), 1.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.mark.parametrize("name", preset_names())
def test_mj_ray_on_the_exact_solids_matches_the_terrain_function_up_to_the_board_edges(name, rng):
    plan = _plan(name)
    terrain = plan.terrain
    model, data = _solid_model(plan)
    x0, x1, y0, y1 = terrain.bounds()
    checked = 0
    for x, y in zip(rng.uniform(x0, x1, 400), rng.uniform(y0, y1, 400), strict=True):
        if min(_edge_distance(b, x, y) for b in terrain.boards) < 1e-6:
            continue  # on a riser the height is either side's
        assert abs(_ray(model, data, x, y) - terrain.height_at(x, y)) < EXACT_TOL, (x, y)
        checked += 1
    assert checked > 390


def test_the_solids_cover_the_extent_with_boards_and_ground():
    plan = _plan("mocap_board")  # one ramp on the ground: the robot walks on both
    surface = solids(plan.terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH))
    boards = [p for p in surface.prisms if p.board is not None]
    ground = [p for p in surface.prisms if p.board is None]
    assert len(boards) == 1 and 1 <= len(ground) <= 4
    area = sum((p.x_max - p.x_min) * (p.y_max - p.y_min) for p in surface.prisms)
    extent = (surface.x_max - surface.x_min) * (surface.y_max - surface.y_min)
    assert area == pytest.approx(extent, rel=1e-12)  # no gap, no overlap
    model, data = _solid_model(plan)
    near_end = plan.terrain.boards[0].x_min
    assert _ray(model, data, near_end - 0.01, 0.0) == pytest.approx(0.0, abs=EXACT_TOL)  # ground
    assert _ray(model, data, near_end + 1e-3, 0.0) > 0.44  # a vertical riser: the 0.45 m step up


@pytest.mark.parametrize("name", preset_names())
def test_the_heightfield_matches_the_plan_at_every_foothold(name):
    plan = _plan(name)
    hf = rasterize(plan.terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH))
    model = _model(hf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for f in plan.footholds:
        assert abs(_ray(model, data, f.position[0], f.position[1]) - f.position[2]) < FOOTHOLD_TOL


def test_a_bump_at_positive_x_and_y_is_found_there_by_mj_ray():
    bump = Board(0.8, 1.2, 0.3, 0.7, (1.0, 0.5, 0.1))
    floor = Board(-2.0, 2.0, -1.0, 1.0, (0.0, 0.0, 0.0))
    hf = rasterize(Terrain((bump, floor)), margin=0.0)
    model = _model(hf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert _ray(model, data, 1.0, 0.5) == pytest.approx(0.1, abs=1e-6)
    for x, y in ((1.0, -0.5), (-1.0, 0.5), (-1.0, -0.5)):
        assert _ray(model, data, x, y) == pytest.approx(0.0, abs=1e-6)
    # the stored data agree: row 0 is -y, column 0 is -x
    assert hf.heights[-1, -1] == 0.0
    i, j = round((0.5 - hf.y_min) / hf.cell), round((1.0 - hf.x_min) / hf.cell)
    assert hf.heights[i, j] == pytest.approx(0.1)


def test_absolute_heights_survive_normalisation_below_and_above_zero():
    low = Board(-1.0, 0.0, -1.0, 1.0, (-0.5, 0.0, -0.3))
    high = Board(0.0, 1.0, -1.0, 1.0, (0.5, 0.0, 0.2))
    hf = rasterize(Terrain((low, high), ground_height=-0.3), margin=0.5)
    model = _model(hf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert _ray(model, data, -0.5, 0.0) == pytest.approx(-0.3, abs=1e-6)
    assert _ray(model, data, 0.5, 0.0) == pytest.approx(0.2, abs=1e-6)
    assert hf.userdata.min() == 0.0
    assert hf.userdata.max() == 1.0


def test_a_constant_raised_terrain_keeps_its_height():
    hf = rasterize(Terrain((Board(-1.0, 1.0, -1.0, 1.0, (0.0, 0.0, 0.3)),), ground_height=0.3), margin=0.2)
    model = _model(hf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert _ray(model, data, 0.1, -0.2) == pytest.approx(0.3, abs=1e-9)
    assert np.all(hf.userdata == 0.0)


def test_grid_vertices_lie_on_multiples_of_the_cell():
    hf = rasterize(_plan("inclined").terrain)
    xs, ys = hf.vertex_xy()
    assert np.allclose(xs / hf.cell, np.round(xs / hf.cell), atol=1e-9)
    assert np.allclose(ys / hf.cell, np.round(ys / hf.cell), atol=1e-9)
    assert hf.size[0] == pytest.approx((hf.x_max - hf.x_min) / 2)
    assert hf.userdata.shape == (hf.nrow * hf.ncol,)


def test_height_noise_is_seeded_and_has_the_requested_amplitude():
    terrain = _plan("flat").terrain
    noise = HeightNoise(amplitude_m=0.01, correlation_m=0.2)
    a = rasterize(terrain, noise=noise, rng=np.random.default_rng(3))
    b = rasterize(terrain, noise=noise, rng=np.random.default_rng(3))
    c = rasterize(terrain, noise=noise, rng=np.random.default_rng(4))
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, c.heights)
    assert a.heights.std() == pytest.approx(0.01, rel=1e-9)
    # correlated: neighbouring vertices differ much less than the amplitude
    assert np.abs(np.diff(a.heights, axis=1)).mean() < 0.2 * 0.01


def test_noise_without_a_generator_is_refused():
    with pytest.raises(TerrainError, match="rng"):
        rasterize(_plan("flat").terrain, noise=HeightNoise(0.01, 0.1))


@pytest.mark.parametrize("cell", [0.0, -0.01, math.nan, math.inf])
def test_bad_cell_sizes_are_refused(cell):
    with pytest.raises(TerrainError, match="cell"):
        rasterize(_plan("flat").terrain, cell=cell)


def test_bad_noise_parameters_are_refused():
    with pytest.raises(TerrainError, match="amplitude_m"):
        HeightNoise(-0.01, 0.1)


# these tests are about risers: the paper's flat feet on its fixed surface (at 0.3 m steps the reach
# surface of the heel-to-toe preset asks for a pulling leg at step 11, a limit of planner.reach_surface)
PAPER_SURFACE = {
    "com_surface": '"fixed"',
    "reach.rolling": "false",
    "start.foot_x": "-0.3",  # a full step's stances, as before heel-to-toe (24 steps of 0.3 m)
    "stop.foot_x": "7.5",
}


def test_a_foothold_too_close_to_a_riser_is_refused_naming_the_step():
    # risers 0.15 m away
    plan = planner.plan(build_preset("inclined", overrides={"step_length": "0.3", **PAPER_SURFACE}))
    hf = rasterize(plan.terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH))
    with pytest.raises(RiserTooClose, match=r"step 0 \(right foot") as info:
        check_footholds(plan, hf, SOLE_HALF_LENGTH)
    assert info.value.step == 0
    assert info.value.distance == pytest.approx(0.15)
    assert info.value.required == pytest.approx(SOLE_HALF_LENGTH + DEFAULT_CELL)


def test_footholds_far_from_risers_pass_and_continuous_boards_are_no_risers():
    inclined = planner.plan(build_preset("inclined"))  # risers 0.3 m from every foothold
    check_footholds(inclined, rasterize(inclined.terrain, bounds=plan_bounds(inclined)), SOLE_HALF_LENGTH)
    slope = planner.plan(build_preset("slope"))  # board edges 0.225 m away, but the boards meet flush
    check_footholds(slope, rasterize(slope.terrain, cell=0.1), SOLE_HALF_LENGTH)


def test_a_foothold_off_the_terrain_is_refused():
    plan = _plan("mocap_board")  # its stance footholds stand on the ground beyond the board
    with pytest.raises(TerrainError, match="inside the terrain"):
        check_footholds(plan, rasterize(plan.terrain, margin=0.1), SOLE_HALF_LENGTH)
    with pytest.raises(TerrainError, match="inside the terrain"):
        check_footholds(plan, solids(plan.terrain, margin=0.1), SOLE_HALF_LENGTH)


def test_on_exact_solids_a_riser_needs_only_the_sole_reach():
    # risers 0.15 m away
    plan = planner.plan(build_preset("inclined", overrides={"step_length": "0.3", **PAPER_SURFACE}))
    surface = solids(plan.terrain, bounds=plan_bounds(plan, SOLE_HALF_LENGTH))
    check_footholds(plan, surface, SOLE_HALF_LENGTH)  # 0.15 m >= 0.1325 m: a vertical step is clear
    with pytest.raises(RiserTooClose, match="half the sole length") as info:
        check_footholds(plan, surface, 0.16)
    assert info.value.required == pytest.approx(0.16)
