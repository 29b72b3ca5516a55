"""Reference motions: recorded human grasps as validated files, retargeted onto the MyoHand."""

from exoglove.references.motion import ReferenceFormatError, ReferenceMotion

__all__ = ["ReferenceFormatError", "ReferenceMotion"]
