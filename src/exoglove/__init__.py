"""exoglove: personalised controllers for a virtual soft exoglove on the MyoSuite MyoHand.

The package is laid out as the pipeline it implements:
``references`` (recorded grasps retargeted onto the hand) -> ``sim`` (the MuJoCo scene)
-> ``envs`` -> ``training`` -> ``evaluation``.
"""

__version__ = "0.1.0"
