"""exoglove: personalised controllers for a virtual soft exoglove on the MyoSuite MyoHand.

The package is laid out as the pipeline it implements:
``references`` (recorded grasps retargeted onto the hand) -> ``sim`` (the MuJoCo scene)
-> ``envs`` -> ``training`` -> ``evaluation``.
"""

__version__ = "0.1.0"

import os as _os

# Offscreen rendering needs a GL backend chosen before MuJoCo is first imported. Without a display and
# without a choice made, take OSMesa (software, present wherever libosmesa6 is): GLFW, MuJoCo's default,
# cannot make a context on a headless machine (`mjr_makeContext` failed at the end of a 4-minute run).
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY") and not _os.environ.get("WAYLAND_DISPLAY"):
    _os.environ["MUJOCO_GL"] = "osmesa"
    _os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import exoglove.envs  # noqa: E402,F401  (registers exoglove/Track-<object>-v0, as `import myosuite` does)
