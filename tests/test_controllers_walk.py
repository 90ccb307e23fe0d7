"""A short closed-loop walk: plan -> IK -> whole-body QP + MuJoCo on the flat plane (about 4 s)."""

import mujoco
import numpy as np
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

from controllers.wbc import WholeBodyController

PELVIS_MIN = 0.6  # m, below this the robot has fallen
TILT_MAX = 0.5  # rad of torso tilt


def test_the_biped_walks_a_short_flat_plan_to_the_end_without_falling() -> None:
    model, plan = flat_model(), walkable_plan()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    mujoco.mj_forward(model, data)
    wbc = WholeBodyController(model, plan, walkable_trajectory())
    pelvis, torso = model.body("pelvis").id, model.body("torso").id
    errors, modes = [], []
    for _ in range(int((plan.duration + 0.3) / model.opt.timestep)):
        result = wbc.compute(data)
        errors.append(np.linalg.norm(data.subtree_com[pelvis] - result.com_reference))
        modes.append(result.mode)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
        assert data.xpos[pelvis][2] > PELVIS_MIN, f"fell at t = {data.time:.3f} s"
        assert np.arccos(np.clip(data.xmat[torso][8], -1, 1)) < TILT_MAX
    errors = np.array(errors)
    assert set(modes) == {"ok"}, "no QP failure"
    assert not wbc.failed
    assert np.sqrt(np.mean(errors**2)) < 0.03 and errors.max() < 0.06
    landed = {e.step for e in wbc.schedule.touchdowns}
    assert landed >= {s.index for s in plan.steps[1:]}, "every planned step landed"
    held = {(f.foot, f.land_time): f for f in plan.footholds}
    for event in wbc.schedule.touchdowns:
        target = np.array(held[(event.side, event.planned_time)].position)
        assert np.hypot(*(event.position[:2] - target[:2])) < 0.02
