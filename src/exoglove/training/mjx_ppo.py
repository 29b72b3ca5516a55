"""Training on MJX with Brax PPO, into the same run folder as a CPU run.

``exoglove train manipulation --backend mjx`` runs Brax's PPO (``brax.training.agents.ppo``) on
:class:`~exoglove.envs.mjx_tracking.MjxTrackingEnv`, batched on the JAX device. The networks are Brax's
with the project's shapes, so that a policy exports exactly to Stable-Baselines3: ``PPOConfig.net_arch``
hidden layers with tanh for both policy and value, a Gaussian with a state-independent log standard
deviation starting at ``PPOConfig.log_std_init`` and no tanh squashing (the env clips actions, as SB3's
``predict`` does). :func:`export_policy` copies the weights into an SB3 ``PPO`` and Brax's observation
statistics into a ``VecNormalize``; the run folder then holds ``final/model.zip`` and
``final/vecnormalize.pkl`` like any other run, and ``exoglove evaluate`` plays it on the CPU env.
The learning curve is made the same way too: each Brax evaluation point exports the policy and plays
``eval_trials`` deterministic trials on the CPU env. Brax's settings and the JAX device are written to
``brax_ppo.json`` beside ``config.json``, Brax's own metrics to ``logs/session-1/brax_metrics.jsonl``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tyro

from exoglove.errors import UserError
from exoglove.files import write_json
from exoglove.training.runs import RunConfig, RunFolder, package_versions

#: What ``brax_ppo.json`` records the versions of.
JAX_PACKAGES = ("jax", "jaxlib", "brax", "mujoco-mjx", "flax", "optax")


@dataclasses.dataclass(frozen=True)
class BraxPPOConfig:
    """Brax PPO settings; defaults are MuJoCo Playground's for its manipulation tasks
    (``manipulation_params.brax_ppo_config``: 8192 envs, unroll 40, 32 minibatches of 256, 4 updates per
    batch, γ 0.99, lr 3e-4, entropy 1e-2, gradient norm 1). The network shape and initial noise are the
    run's ``PPOConfig`` (``net_arch``, ``log_std_init``), so the policy exports to SB3. On the command
    line each field is ``--brax-<field>`` (e.g. ``--brax-num-envs``)."""

    num_envs: Annotated[int, tyro.conf.arg(name="brax-num-envs")] = 8192
    """Parallel environments on the device."""
    unroll_length: Annotated[int, tyro.conf.arg(name="brax-unroll-length")] = 40
    """Steps each environment runs per rollout."""
    batch_size: Annotated[int, tyro.conf.arg(name="brax-batch-size")] = 256
    """Environments per minibatch (Brax's unit: ``batch_size × unroll_length`` transitions)."""
    num_minibatches: Annotated[int, tyro.conf.arg(name="brax-num-minibatches")] = 32
    """Minibatches per update (``batch_size × num_minibatches`` must be a multiple of ``num_envs``)."""
    num_updates_per_batch: Annotated[int, tyro.conf.arg(name="brax-num-updates-per-batch")] = 4
    """Passes over each rollout."""
    discounting: Annotated[float, tyro.conf.arg(name="brax-discounting")] = 0.99
    """Discount factor."""
    learning_rate: Annotated[float, tyro.conf.arg(name="brax-learning-rate")] = 3e-4
    """Adam learning rate."""
    entropy_cost: Annotated[float, tyro.conf.arg(name="brax-entropy-cost")] = 1e-2
    """Entropy coefficient."""
    clipping_epsilon: Annotated[float, tyro.conf.arg(name="brax-clipping-epsilon")] = 0.2
    """PPO clip range."""
    gae_lambda: Annotated[float, tyro.conf.arg(name="brax-gae-lambda")] = 0.95
    """GAE λ."""
    max_grad_norm: Annotated[float, tyro.conf.arg(name="brax-max-grad-norm")] = 1.0
    """Gradient clipping."""
    reward_scaling: Annotated[float, tyro.conf.arg(name="brax-reward-scaling")] = 1.0
    """Reward multiplier inside the loss."""
    num_evals: Annotated[int, tyro.conf.arg(name="brax-num-evals")] = 10
    """Learning-curve points (CPU trials of the exported policy), the first before training."""
    num_eval_envs: Annotated[int, tyro.conf.arg(name="brax-num-eval-envs")] = 128
    """Environments of Brax's own evaluation on the device (logged with the curve's steps)."""
    run_evals: Annotated[bool, tyro.conf.arg(name="brax-run-evals")] = True
    """Run Brax's on-device evaluation at each point (off for smoke runs: one compilation less)."""

    def __post_init__(self):
        for label in ("num_envs", "unroll_length", "batch_size", "num_minibatches", "num_updates_per_batch",
                      "num_evals", "num_eval_envs"):
            if getattr(self, label) < 1:
                raise UserError(f"--brax-{label.replace('_', '-')} must be >= 1, got {getattr(self, label)}")
        if (self.batch_size * self.num_minibatches) % self.num_envs:
            raise UserError(f"--brax-batch-size × --brax-num-minibatches ({self.batch_size} × {self.num_minibatches}) "
                            f"must be a multiple of --brax-num-envs ({self.num_envs})")

    @property
    def steps_per_update(self) -> int:
        """Environment steps per Brax training step."""
        return self.batch_size * self.unroll_length * self.num_minibatches


def network_factory(config: RunConfig):
    """Brax's PPO networks in the shape of the run's SB3 policy (see the module docstring)."""
    from brax.training.agents.ppo import networks as ppo_networks
    from flax import linen

    hidden = tuple(config.ppo.net_arch)
    return functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=hidden,
                             value_hidden_layer_sizes=hidden, activation=linen.tanh, distribution_type="normal",
                             noise_std_type="log", init_noise_std=math.exp(config.ppo.log_std_init))


def _dense(layer: dict) -> tuple[np.ndarray, np.ndarray]:
    """(weight as torch's (out, in), bias) of a flax Dense layer."""
    return np.asarray(layer["kernel"], dtype=np.float32).T, np.asarray(layer["bias"], dtype=np.float32)


def _copy_layers(torch_layers, flax_layers: list[dict]) -> None:
    import torch

    with torch.no_grad():
        for linear, layer in zip(torch_layers, flax_layers, strict=True):
            weight, bias = _dense(layer)
            linear.weight.copy_(torch.tensor(weight))
            linear.bias.copy_(torch.tensor(bias))


def export_policy(params: Any, env, config: RunConfig, env_steps: int):
    """An SB3 ``PPO`` and ``VecNormalize`` holding Brax's ``params`` (normaliser, policy, value) for the
    CPU env ``env``: same layers, weights, log-std and observation statistics, so the deterministic
    actions agree (float32 rounding aside). ``env_steps`` becomes the model's ``num_timesteps``."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from exoglove.training.ppo import make_ppo

    normalizer_params, policy_params, value_params = params
    vec = DummyVecEnv([lambda: env])
    normalizer = VecNormalize(vec, norm_obs=True, norm_reward=False, clip_obs=np.inf)
    std = np.asarray(normalizer_params.std, dtype=np.float64)
    normalizer.obs_rms.mean = np.asarray(normalizer_params.mean, dtype=np.float64)
    normalizer.obs_rms.var = std ** 2 - normalizer.epsilon  # VecNormalize divides by sqrt(var + epsilon)
    count = normalizer_params.count  # Brax's UInt64: two 32-bit halves
    normalizer.obs_rms.count = float(np.asarray(count.hi)) * 2.0 ** 32 + float(np.asarray(count.lo))
    normalizer.training = False
    model = make_ppo(normalizer, config.ppo, config.seed)
    policy, hidden = model.policy, len(config.ppo.net_arch)
    brax_policy, brax_value = policy_params["params"], value_params["params"]
    _copy_layers(policy.mlp_extractor.policy_net[::2], [brax_policy["MLP_0"][f"hidden_{i}"] for i in range(hidden)])
    _copy_layers([policy.action_net], [brax_policy["Dense_0"]])
    _copy_layers(list(policy.mlp_extractor.value_net[::2]) + [policy.value_net],
                 [brax_value[f"hidden_{i}"] for i in range(hidden + 1)])
    with torch.no_grad():
        policy.log_std.copy_(torch.tensor(np.asarray(brax_policy["std_logparam"]["log_value"], dtype=np.float32)))
    model.num_timesteps = int(env_steps)
    return model, normalizer


def _write_settings(folder: RunFolder, brax: BraxPPOConfig) -> None:
    import jax

    write_json(folder.path / "brax_ppo.json", {"backend": "mjx", "brax": dataclasses.asdict(brax),
                                               "device": str(jax.devices()[0]), "versions": package_versions(JAX_PACKAGES)})


def require_jax() -> None:
    """A one-line :class:`UserError` when the MJX backend's packages are not installed."""
    import importlib.util

    missing = [name for name in ("jax", "brax", "mujoco.mjx") if importlib.util.find_spec(name.split(".")[0]) is None]
    if missing:
        raise UserError(f"the MJX backend needs {', '.join(missing)}: pip install -e '.[mjx]'")


def _check(config: RunConfig) -> None:
    require_jax()
    if config.stage != "manipulation":
        raise UserError(f"--backend mjx trains the manipulation stage only, not {config.stage!r}")
    if len(config.references) != 1:
        raise UserError(f"--backend mjx trains on one reference, got {len(config.references)}")
    if config.init_from:
        raise UserError("--init-from is not supported with --backend mjx (it starts from an SB3 policy)")


def _restore_device_put_replicated() -> None:
    """Brax 0.14.2 (the newest release) still calls ``jax.device_put_replicated``, which JAX 0.10 removed
    (it raises an AttributeError); give JAX back the replacement its pmap migration guide names —
    the value stacked once per device, sharded over those devices — when it is missing."""
    import jax

    if hasattr(jax, "device_put_replicated"):
        return

    def device_put_replicated(value, devices):
        sharding = jax.sharding.NamedSharding(jax.sharding.Mesh(np.array(devices), ("devices",)),
                                              jax.sharding.PartitionSpec("devices"))
        return jax.tree.map(lambda leaf: jax.device_put(np.stack([np.asarray(leaf)] * len(devices)), sharding), value)

    jax.device_put_replicated = device_put_replicated


def run_brax_ppo(env, config: RunConfig, brax: BraxPPOConfig, at_evaluation=lambda *args: None,
                 log_metrics=lambda *args: None):
    """Brax PPO on the MJX task ``env`` for ``config.steps`` (rounded up to whole Brax training steps);
    ``at_evaluation(env_steps, make_policy, params)`` runs at each of ``brax.num_evals`` points and
    ``log_metrics(env_steps, metrics)`` gets Brax's metrics there. Returns ``(make_policy, params)``.
    Needs no torch: the GPU check runs this alone."""
    from brax.training.agents.ppo import train as ppo

    _restore_device_put_replicated()
    make_policy, params, _ = ppo.train(
        environment=env, num_timesteps=config.steps, episode_length=env.max_episode_steps,
        num_envs=brax.num_envs, unroll_length=brax.unroll_length, batch_size=brax.batch_size,
        num_minibatches=brax.num_minibatches, num_updates_per_batch=brax.num_updates_per_batch,
        discounting=brax.discounting, learning_rate=brax.learning_rate, entropy_cost=brax.entropy_cost,
        clipping_epsilon=brax.clipping_epsilon, gae_lambda=brax.gae_lambda, max_grad_norm=brax.max_grad_norm,
        reward_scaling=brax.reward_scaling, normalize_observations=True, bootstrap_on_timeout=True,
        network_factory=network_factory(config), seed=config.seed, num_evals=brax.num_evals,
        num_eval_envs=brax.num_eval_envs, run_evals=brax.run_evals, deterministic_eval=True,
        policy_params_fn=at_evaluation, progress_fn=log_metrics,
    )
    return make_policy, params


def train_mjx(run_dir: str | Path, config: RunConfig, brax: BraxPPOConfig = BraxPPOConfig(), progress: bool = True):
    """Train the manipulation run ``config`` with Brax PPO on MJX into the run folder ``run_dir``.

    Returns the folder and Brax's ``(make_policy, params)`` (for checks against the exported policy).
    """
    from exoglove.envs.mjx_tracking import MjxTrackingEnv
    from exoglove.references.motion import ReferenceMotion
    from exoglove.training.stages import STAGES
    from exoglove.training.train import append_curve_row, save_final_policy

    _check(config)
    env = MjxTrackingEnv(ReferenceMotion.load(config.references[0]), config.tracking)  # refuses what MJX cannot run
    _, eval_envs = STAGES[config.stage].setup(config)
    folder = RunFolder(run_dir)
    folder.create(config)
    _write_settings(folder, brax)
    start = time.perf_counter()
    exported = {}

    log_file = folder.new_session_log_dir() / "brax_metrics.jsonl"

    def log_metrics(env_steps: int, metrics: dict) -> None:
        with log_file.open("a") as handle:
            handle.write(json.dumps({"env_steps": env_steps, **{k: float(v) for k, v in metrics.items()}}) + "\n")

    def at_evaluation(env_steps: int, make_policy, params) -> None:
        model, normalizer = export_policy(params, env.cpu_env, config, env_steps)
        append_curve_row(folder.learning_curve, model, normalizer, eval_envs, config.eval_trials,
                         time.perf_counter() - start)
        exported.update(model=model, normalizer=normalizer)
        if progress:
            print(f"mjx: {env_steps} env steps, {time.perf_counter() - start:.0f} s", flush=True)

    make_policy, params = run_brax_ppo(env, config, brax, at_evaluation, log_metrics)
    final_steps = exported["model"].num_timesteps
    if final_steps != config.steps:
        folder.update_steps(final_steps)
    save_final_policy(folder, exported["model"], exported["normalizer"])
    return folder, (make_policy, params)
