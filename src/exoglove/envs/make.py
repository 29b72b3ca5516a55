"""gymnasium's entry point for the tracking task (``exoglove/Track-<object>-v0``, :mod:`exoglove.envs`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from exoglove.envs.tracking import TrackingEnv
from exoglove.errors import UserError
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.config import TrackingConfig


def make_tracking_env(object_name: str | None = None, reference: ReferenceMotion | str | Path | None = None,
                      config: TrackingConfig = TrackingConfig(), **kwargs: Any) -> TrackingEnv:
    """Build a :class:`TrackingEnv` from a reference file or object, or the object's synthetic reference.

    Args:
        object_name: YCB object; without ``reference``, its synthetic power-grasp reference is used.
        reference: A :class:`ReferenceMotion` or the path of a reference npz.
        config: Task settings.
    """
    if reference is None:
        if object_name is None:
            raise UserError("make_tracking_env needs an object_name or a reference")
        from exoglove.references.synthetic import synthesize

        reference = synthesize(object_name)
    elif not isinstance(reference, ReferenceMotion):
        reference = ReferenceMotion.load(reference)
    if object_name is not None and reference.object_name != object_name:
        raise UserError(f"reference {reference.name!r} is of {reference.object_name!r}, not {object_name!r}")
    return TrackingEnv(reference, config, **kwargs)
