"""The naming contract every robot under ``models/`` (and every ``--robot``) follows.

``models/README.md`` states it for people; this module states it for code. Nothing else in
footplace spells a robot's element names.

* Body 1 (the first body under ``worldbody``) is ``pelvis`` with a free joint, and every other
  body of the robot descends from it: mink's ``ComTask`` reads ``data.subtree_com[1]``.
* ``torso``: the upper body the controllers keep upright.
* Per side (``left`` on +y, ``right`` on -y): the site ``{side}_sole`` at the centre of the sole,
  on its contact plane (z along the sole normal, x forward); on the site's body the four sphere
  geoms ``{side}_sole_{front|back}_{left|right}`` whose lowest points span the sole rectangle in
  that plane; hinge joints ``{side}_hip_pitch``, ``{side}_knee`` and ``{side}_ankle_pitch``, the
  sagittal chain whose joint centres give the leg's segment lengths (``knee`` = 0 is the straight
  leg).
* Every non-free degree of freedom is driven by exactly one joint ``motor`` with a ``ctrlrange``
  (its torque limit, times ``gear``).
* Keyframe ``stand``: a statically balanced stance, both soles flat on z = 0.
* ``scene.xml`` in the robot's folder includes the robot and adds a ``floor`` plane geom in
  ``worldbody`` (replaced by the terrain in walks).
"""

from __future__ import annotations

from planner.side import Side

ROOT_BODY = "pelvis"
TORSO_BODY = "torso"
FLOOR_GEOM = "floor"
STAND_KEY = "stand"
SCENE_FILE = "scene.xml"
CORNERS = ("front_left", "front_right", "back_left", "back_right")
TOE_CORNERS = ("front_left", "front_right")
HEEL_CORNERS = ("back_left", "back_right")
SAGITTAL_JOINTS = ("hip_pitch", "knee", "ankle_pitch")  # proximal to distal
FREE_DOFS = 6  # dofs of the floating base: 3 linear (world frame) + 3 angular (body frame)
FREE_QPOS = 7  # its qpos entries: position + quaternion (w, x, y, z)


def sole_site(side: Side) -> str:
    """The sole-centre site of a foot, e.g. ``left_sole``."""
    return f"{side.value}_sole"


def corner_geom(side: Side, corner: str) -> str:
    """The collision sphere at one corner of a sole, e.g. ``left_sole_front_left``."""
    return f"{side.value}_sole_{corner}"


def leg_joint(side: Side, joint: str) -> str:
    """A leg joint, e.g. ``left_knee``."""
    return f"{side.value}_{joint}"
