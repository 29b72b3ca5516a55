"""Environments: the hand–object tracking task and its vectorised form.

Importing this package registers ``exoglove/Track-<object>-v0`` for every catalogued YCB object; each
follows the object's synthetic reference unless a ``reference=`` file is given to ``gymnasium.make``.
"""

import gymnasium as gym

from exoglove.sim.objects import catalogue

ENTRY_POINT = "exoglove.envs.make:make_tracking_env"


def env_id(object_name: str) -> str:
    """The registered gymnasium id of the tracking task for ``object_name``."""
    return f"exoglove/Track-{object_name}-v0"


for _name in catalogue():
    if env_id(_name) not in gym.registry:
        gym.register(id=env_id(_name), entry_point=ENTRY_POINT, kwargs={"object_name": _name})
