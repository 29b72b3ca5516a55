"""Glove and benchmark commands: ``exoglove glove probe|show``, ``exoglove bench env|train``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.errors import UserError

from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import load_impairment
from exoglove.sim.scene import PhysicsConfig


@dataclasses.dataclass(frozen=True)
class BenchEnv:
    """Measure env steps/s side by side: raw mj_step, exoglove's env, MyoSuite's TrackEnv, the vec env;
    with ``--backend mjx``, the MJX task on the JAX device: throughput, compile time and parity with
    the CPU env."""

    steps: int = 600
    """Control steps per measurement."""
    rounds: int = 3
    """Interleaved rounds; the median is reported."""
    n_envs: int = 16
    """Environments in the vectorised measurement."""
    json: bool = False
    """Print the result as one JSON object."""
    backend: Literal["cpu", "mjx"] = "cpu"
    """``cpu``: the CPU measurements above; ``mjx``: the MJX task (``--batch-sizes``, ``--mjx-steps``)."""
    batch_sizes: tuple[int, ...] = (8,)
    """MJX: batch sizes to measure (each compiles once)."""
    mjx_steps: int = 5
    """MJX: control steps per throughput measurement."""
    parity_steps: int = 5
    """MJX: control steps of the parity rollout against the CPU env."""
    reference: Path | None = None
    """MJX: reference npz to run (default: the tomato can's synthetic reference)."""

    def run(self) -> None:
        if self.backend == "mjx":
            if min(self.batch_sizes, default=0) < 1 or self.mjx_steps < 1 or self.parity_steps < 1:
                raise UserError("--batch-sizes (at least one), --mjx-steps and --parity-steps must be >= 1")
            from exoglove.envs.mjx_speed import benchmark_mjx
            from exoglove.training.mjx_ppo import require_jax

            require_jax()
            result = benchmark_mjx(self.batch_sizes, self.mjx_steps, self.parity_steps, reference=self.reference)
        else:
            from exoglove.envs.speed import benchmark_env

            result = benchmark_env(self.steps, self.rounds, self.n_envs)
        if self.json:
            print(json.dumps(result))
        else:
            for key, value in result.items():
                print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")


@dataclasses.dataclass(frozen=True)
class GloveProbe:
    """Settle the relaxed hand, pull each glove cable, print the PIP-to-wrist distances and forces."""

    impairment: str = "healthy"
    """Impairment profile name or YAML file."""
    finger_force_limit_n: float | None = None
    """Force limit (N) of both finger cables (default: the glove's 40 N)."""
    json: bool = False
    """Print the result as one JSON object."""

    def run(self) -> None:
        from exoglove.sim.glove_probe import probe_glove

        glove = GloveConfig()
        if self.finger_force_limit_n is not None:
            glove = dataclasses.replace(glove, contraction_force_limit_n=self.finger_force_limit_n,
                                        extension_force_limit_n=self.finger_force_limit_n)
        result = probe_glove(load_impairment(self.impairment), glove)
        print(json.dumps(result) if self.json else json.dumps(result, indent=2))


@dataclasses.dataclass(frozen=True)
class GloveShow:
    """Render the hand wearing the glove, relaxed and with the contraction cable pulled (set MUJOCO_GL)."""

    png: Path
    """Image to write (two views side by side)."""
    contraction: float = 1.0
    """Contraction command of the second view."""

    def run(self) -> None:
        from exoglove.sim.glove_render import render_glove

        print(render_glove(self.png, self.contraction))


@dataclasses.dataclass(frozen=True)
class GloveCommands:
    """The exoglove."""

    command: Union[Annotated[GloveProbe, tyro.conf.subcommand("probe")],
                   Annotated[GloveShow, tyro.conf.subcommand("show")]]


@dataclasses.dataclass(frozen=True)
class BenchTrain:
    """Measure PPO training throughput (env steps/s including updates) beside the vec env's and raw
    physics on one core, with their ratios to cores × raw."""

    steps: int = 16384
    """Environment steps of training to time."""
    n_envs: int = 16
    """Parallel environments."""
    rounds: int = 2
    """Interleaved rounds; the median is reported."""
    json: bool = False
    """Print the result as one JSON object."""
    physics: PhysicsConfig = PhysicsConfig()
    """Solver options of the benchmark's scene (default: myodm's physics as it is)."""
    task: Literal["prior", "residual", "glove"] = "prior"
    """``prior`` (plain muscles, synthetic tomato can), ``residual`` (the method's task, same reference) or ``glove``
    (the committed tomato-can hand frozen, sarcopenia; run from the repository root)."""

    def run(self) -> None:
        from exoglove.training.speed import benchmark_training

        result = benchmark_training(self.steps, self.n_envs, self.rounds, physics=self.physics, task=self.task)
        print(json.dumps(result) if self.json else "\n".join(f"{k}: {v}" for k, v in result.items()))


@dataclasses.dataclass(frozen=True)
class BenchCommands:
    """Benchmarks."""

    command: Union[
        Annotated[BenchEnv, tyro.conf.subcommand("env")],
        Annotated[BenchTrain, tyro.conf.subcommand("train")],
    ]
