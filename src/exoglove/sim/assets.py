"""Where the pinned MyoSuite package keeps the models this project builds on."""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

from exoglove.errors import UserError


@functools.cache
def myosuite_root() -> Path:
    """Folder of the installed ``myosuite`` package, found without importing it.

    Importing myosuite registers hundreds of gym environments and prints a banner; the scene only
    needs its asset files.
    """
    spec = importlib.util.find_spec("myosuite")
    if spec is None or spec.origin is None:
        raise UserError("myosuite is not installed; install exoglove with `pip install -e .`")
    return Path(spec.origin).parent


def tabletop_xml() -> Path:
    """MyoDex's tabletop scene: MyoHand on a 6-DoF arm mount above a granite table."""
    return myosuite_root() / "envs/myo/assets/hand/myohand_tabletop.xml"


def ycb_objects_xml() -> Path:
    """The YCB_sim collection model: every YCB object with its mesh, collision geoms and mass."""
    return myosuite_root() / "simhive/YCB_sim/ycb_objects.xml"


def myodex_motions_dir() -> Path:
    """The MyoDex reference motions shipped inside myosuite 2.x."""
    return myosuite_root() / "envs/myo/myodm/data"
