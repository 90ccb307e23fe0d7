"""The one name lookup of footplace: element ids by name, never a silent -1.

MuJoCo's ``mj_name2id`` returns -1 for an unknown name, and -1 indexes the last element of every
array; :func:`lookup` raises :class:`~models.errors.NameNotFound` with the valid names instead.
"""

from __future__ import annotations

import mujoco

from models.errors import NameNotFound

_COUNT = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_HFIELD: "nhfield",
    mujoco.mjtObj.mjOBJ_KEY: "nkey",
}


def names(model: mujoco.MjModel, obj: mujoco.mjtObj) -> list[str]:
    """Names of every element of one type (unnamed ones as ``""``)."""
    count = int(getattr(model, _COUNT[obj]))
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(count)]


def lookup(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, hint: str = "") -> int:
    """The id of element ``name`` of type ``obj``.

    Raises:
        NameNotFound: listing the valid names of that type.
    """
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        kind = obj.name.removeprefix("mjOBJ_").lower()
        raise NameNotFound(kind, name, [n for n in names(model, obj) if n], hint or "see models/README.md")
    return int(i)
