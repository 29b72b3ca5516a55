"""exoglove: personalised controllers for a virtual soft exoglove on the MyoSuite MyoHand.

The package is laid out as the pipeline it implements:
``references`` (recorded grasps retargeted onto the hand) -> ``sim`` (the MuJoCo scene)
-> ``envs`` -> ``training`` -> ``evaluation``.
"""

__version__ = "0.1.0"

import exoglove.envs  # noqa: E402,F401  (registers exoglove/Track-<object>-v0, as `import myosuite` does)
