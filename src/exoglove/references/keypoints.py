"""Names of hand keypoints and how they map onto the MyoHand."""

from __future__ import annotations

FINGERS = ("thumb", "index", "middle", "ring", "little")

#: DexYCB's 21 hand joints in its order: wrist, then per finger mcp, pip, dip, tip.
DEXYCB_JOINTS = ("wrist",) + tuple(
    f"{finger}_{joint}" for finger in FINGERS for joint in ("mcp", "pip", "dip", "tip")
)

#: The six points every reference has and the retargeting tracks: wrist, then the fingertips.
TRACKED_KEYPOINTS = ("wrist",) + tuple(f"{finger}_tip" for finger in FINGERS)
