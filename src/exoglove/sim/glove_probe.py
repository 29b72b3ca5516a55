"""``exoglove glove probe``: what the glove does to a relaxed hand, for glove designers.

The hand-only scene (no object) with the glove, every muscle at zero activation and the arm mount
held, settles for ``settle_s``: the relaxed MyoHand rests with its fingers straight, at the extension
limit of their joints. Each contraction command is then held for ``settle_s`` from that rest state.
Since a straight finger cannot extend further, each extension command is held from the fully
contracted hand (contraction 1.0 settled, then released). The middle finger's PIP-to-wrist distance
and the cable forces are read at the end of each hold.
"""

from __future__ import annotations

import mujoco
import numpy as np

from exoglove.sim.glove import GLOVE_ACTUATORS, GloveConfig
from exoglove.sim.impairment import Impairment
from exoglove.sim.scene import build_scene, pip_wrist_distance_m

COMMANDS = (0.5, 1.0)


def _hold(model: mujoco.MjModel, data: mujoco.MjData, glove_command: np.ndarray, seconds: float) -> None:
    glove = [model.actuator(name).id for name in GLOVE_ACTUATORS]
    data.ctrl[:] = 0.0
    data.ctrl[glove] = glove_command
    mujoco.mj_step(model, data, nstep=int(round(seconds / model.opt.timestep)))


def _tendon_forces_n(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    return {name.removeprefix("glove_"): float(data.actuator_force[model.actuator(name).id]) for name in GLOVE_ACTUATORS}


def probe_glove(impairment: Impairment | None = None, glove: GloveConfig = GloveConfig(),
                settle_s: float = 1.0, commands: tuple[float, ...] = COMMANDS) -> dict:
    """PIP-to-wrist distance (m) and cable forces (N, negative = pulling) at rest and under each command."""
    model = build_scene(None, impairment, glove)
    rest = mujoco.MjData(model)
    _hold(model, rest, np.zeros(3), settle_s)
    result = {"pip_wrist_m": {"rest": pip_wrist_distance_m(model, rest)},
              "tendon_force_n": {"rest": _tendon_forces_n(model, rest)},
              "impairment": impairment.name if impairment else "healthy",
              "force_limit_n": {"contraction": glove.contraction_force_limit_n,
                                "extension": glove.extension_force_limit_n, "thumb": glove.thumb_force_limit_n}}
    contracted = mujoco.MjData(model)
    mujoco.mj_copyData(contracted, model, rest)
    _hold(model, contracted, np.array([1.0, 0.0, 0.0]), settle_s)
    result["pip_wrist_m"]["contracted"] = pip_wrist_distance_m(model, contracted)
    for axis, (kind, start) in enumerate((("contraction", rest), ("extension", contracted))):
        distances, forces = {}, {}
        for command in commands:
            data = mujoco.MjData(model)
            mujoco.mj_copyData(data, model, start)
            glove_command = np.zeros(3)
            glove_command[axis] = command
            _hold(model, data, glove_command, settle_s)
            distances[str(command)] = pip_wrist_distance_m(model, data)
            forces[str(command)] = _tendon_forces_n(model, data)
        result["pip_wrist_m"][kind] = distances
        result["tendon_force_n"][kind] = forces
    return result
