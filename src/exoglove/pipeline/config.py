"""What ``exoglove run`` does: :class:`PipelineConfig`, its presets (each a named task) and the checks made
before the first stage starts (nothing is written when they fail)."""

from __future__ import annotations

import dataclasses
from typing import Literal
from pathlib import Path

from exoglove.config import from_dict
from exoglove.errors import UserError
from exoglove.files import check_writable_folder, read_yaml
from exoglove.tasks.config import TrackingConfig
from exoglove.references.grasp_config import METHOD_GRASP, load_grasp_settings
from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import Impairment, load_impairment
from exoglove.sim.objects import PAPER_OBJECTS, check_object_name
from exoglove.training.ppo import PPOConfig
from exoglove.training.tasks import TASKS, TaskName


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """What ``exoglove run`` does; ``demo``, ``paper`` and ``paper-faithful`` are presets, a YAML file may set
    any field. ``task`` names the task (``exoglove.training.tasks.TASKS``) that ``tracking``, ``ppo``, ``glove``,
    ``glove_effort_weight`` and ``glove_ppo`` come from (:func:`with_task`); a YAML file's fields are laid over
    the task it names."""

    name: str = "demo"
    """Label of the run."""
    task: TaskName = "residual"
    """The named task the task fields below were taken from (what the runs' ``config.json`` name)."""
    objects: tuple[str, ...] = ("005_tomato_soup_can",)
    """Objects whose manipulation, glove and evaluation stages run."""
    references: str = "synthetic"
    """``synthetic`` (offline: a scripted grasp per object) or a folder of DexYCB-derived files."""
    executable_grasps: bool = True
    """Make every reference's grasp executable after the IK (``exoglove.references.grasp``): the
    fingers on the object, not through it (the synthetic tomato-can grasp then passes the replay and
    torque-PD oracles; see BENCHMARKS.md for the DexYCB sequences)."""
    grasp_settings: str | None = None
    """Per-sequence settings of the executable grasps (``checked``: the packaged table under which the
    paper objects' six subject-01 sequences pass ``reference check``, or a JSON file; see
    ``exoglove reference import --grasp-settings``); ``None``: the default settings for every reference.
    Its mount reach must be the task's (``tracking.scene.mount_reach``)."""
    grasp_search: bool = False
    """Search every recording's executable-grasp settings, oracles in the loop, and keep the grasp that
    passes under perturbation (``exoglove.envs.grasp_search``, what ``reference import`` does by default);
    its grasps are solved for the arm mount's actuator reach, so ``tracking.scene.mount_reach`` must be
    ``actuators``. ``False``: the default settings (or ``grasp_settings``) for every reference."""
    sequences_per_object: int | None = 1
    """How many of each object's references (by file name) the manipulation, glove and evaluation stages train
    and evaluate, each on its own (``None``: all). With 1 their folders are named by the object
    (``manipulation/<object>``, what ``models/`` holds); otherwise by object and reference
    (``manipulation/<object>/<reference>``)."""
    prior_objects: tuple[str, ...] = ()
    """Objects whose references train the prior (default: ``objects``)."""
    prior_steps: int = 16_384
    """Behaviour-prior budget (environment steps)."""
    manipulation_steps: int = 16_384
    """Per-object manipulation budget."""
    manipulation_from_prior: bool = True
    """Start each manipulation stage from the prior (the paper's fine-tuning); ``False``: from scratch (what the
    residual runs that lifted did: BENCHMARKS.md)."""
    glove_steps: int = 8_192
    """Per-object glove budget."""
    transfer_steps: int = 8_192
    """Budget of each of Fig. 5's two runs on a reference the prior has not seen (0: Fig. 5 is not run, nor the
    prior when the manipulation stages start from scratch)."""
    trials: int = 10
    """Evaluation trials per object and condition."""
    impairment: str = "sarcopenia"
    """Impairment profile name (healthy, sarcopenia) or a YAML file (name, everything, groups, muscles)."""
    glove: GloveConfig = TASKS["residual"].glove.glove
    """The glove design."""
    glove_effort_weight: float = TASKS["residual"].glove.effort_weight
    """The glove stage's reward per newton of summed cable force."""
    glove_hand_cmc_strength: Literal["scene", "healthy"] = TASKS["residual"].glove.hand_cmc_strength
    """The muscle strength the frozen hand's CMC plans with in the glove stage and the impaired conditions
    (``exoglove.training.tasks.GloveTask.hand_cmc_strength``)."""
    tracking: TrackingConfig = TASKS["residual"].tracking
    """The task of the manipulation, transfer and glove stages and of the evaluation; the prior's is the
    same with ``PRIOR_TASK`` (R_demo only, random phases, 3% observation noise)."""
    ppo: PPOConfig = TASKS["residual"].settings.ppo
    """PPO hyperparameters of the prior, transfer and manipulation stages."""
    reference_variants: int = TASKS["residual"].settings.reference_variants
    """Re-solved variants of each reference the manipulation and transfer stages train on beside it
    (``TrainingSettings.reference_variants``)."""
    glove_ppo: PPOConfig = TASKS["residual"].glove.settings.ppo
    """PPO hyperparameters of the glove stage."""
    n_envs: int = 8
    """Parallel environments of every training stage."""
    seed: int = 0
    """Seed of every training stage's environments and learner."""
    checkpoint_every: int = 8_192
    """Checkpoint interval of every training stage."""
    eval_every: int = 0
    """Learning-curve interval (0: start and end only)."""
    video_seconds: float = 3.0
    """Length of each video."""
    small_budget: bool = True
    """Say in the report that the budget is small."""

    def __post_init__(self):
        for label in ("prior_steps", "manipulation_steps", "glove_steps", "trials", "n_envs", "checkpoint_every"):
            if getattr(self, label) < 1:
                raise UserError(f"{label} must be >= 1, got {getattr(self, label)}")
        if self.transfer_steps < 0:
            raise UserError(f"transfer_steps must be >= 0 (0: Fig. 5 is not run), got {self.transfer_steps}")
        if self.sequences_per_object is not None and self.sequences_per_object < 1:
            raise UserError(f"sequences_per_object must be >= 1 or null (all), got {self.sequences_per_object}")
        if self.eval_every < 0:
            raise UserError(f"eval_every must be >= 0 (0: start and end only), got {self.eval_every}")
        if self.video_seconds <= 0:
            raise UserError(f"video_seconds must be > 0, got {self.video_seconds}")
        for ppo in (self.ppo, self.glove_ppo):
            ppo.n_steps(self.n_envs)  # steps_per_update must split evenly over the environments

    @property
    def runs_transfer(self) -> bool:
        """Whether Fig. 5's two transfer runs are trained."""
        return self.transfer_steps > 0

    @property
    def runs_prior(self) -> bool:
        """Whether the behaviour prior is trained: Fig. 5 or the manipulation stages start from it."""
        return self.runs_transfer or self.manipulation_from_prior

    @property
    def per_sequence(self) -> bool:
        """Whether the per-object stages run per reference (their folders named ``<object>/<reference>``)."""
        return self.sequences_per_object != 1

    def units(self, references: dict[str, list[Path]]) -> dict[str, Path]:
        """The per-object stages' units: folder name (below ``manipulation/``, ``glove/``, ``evaluation/``) ->
        the reference it trains on, from each object's sorted ``references``."""
        chosen = {name: references[name][:self.sequences_per_object] for name in self.objects}
        if not self.per_sequence:
            return {name: files[0] for name, files in chosen.items()}
        return {f"{name}/{path.stem}": path for name, files in chosen.items() for path in files}

    def scaled(self, factor: float) -> PipelineConfig:
        """Every training budget and the trial count multiplied by ``factor``."""
        if factor <= 0:
            raise UserError(f"--budget-scale must be > 0, got {factor}")
        steps = lambda n: max(int(n * factor), 1)  # noqa: E731
        return dataclasses.replace(self, prior_steps=steps(self.prior_steps), manipulation_steps=steps(self.manipulation_steps),
                                   glove_steps=steps(self.glove_steps),
                                   transfer_steps=steps(self.transfer_steps) if self.runs_transfer else 0,
                                   trials=max(int(round(self.trials * factor)), 1))


def with_task(config: PipelineConfig, task: str) -> PipelineConfig:
    """``config`` running the named task: its scene, rewards and learner, its glove's design, effort and learner."""
    if task not in TASKS:
        raise UserError(f"unknown task {task!r}; give one of {', '.join(TASKS)}")
    spec = TASKS[task]
    return dataclasses.replace(config, task=task, tracking=spec.tracking, ppo=spec.settings.ppo,
                               reference_variants=spec.settings.reference_variants, glove=spec.glove.glove,
                               glove_effort_weight=spec.glove.effort_weight, glove_ppo=spec.glove.settings.ppo,
                               glove_hand_cmc_strength=spec.glove.hand_cmc_strength)


_PAPER_OBJECTS = ("002_master_chef_can", "004_sugar_box", "005_tomato_soup_can")
#: ``demo``: the method (the residual task) on the synthetic tomato-can grasp, offline, sized to lift within 10 minutes
#: on 2 cores: from scratch, 16 environments, the object assist withdrawn over 75k env steps and the task's lr 3e-4
#: lift that can by ~150k env steps (at lr 1e-4: ~300k; BENCHMARKS.md, session 15: 93.8–100% lift phase at 150k on
#: three seeds), on the grasp the package ships (``exoglove.references.synthetic.SHIPPED_GRASPS``); the glove keeps a
#: token budget of one update (it learns nothing in it) and Fig. 5 is left out (with the prior it needs: in 10
#: minutes they learn nothing; a YAML file's ``transfer_steps: 4096`` brings them back).
#: ``paper``: the method trained under the perturbations a real grasp meets (re-solved grasps included), on the paper's objects of the
#: subject-01 recordings, with budgets sized for a 2-core machine (BENCHMARKS.md: 0.3–0.7M env steps lifted
#: the committed sequences). ``paper-faithful``: the paper's own set-up (its task, TCDM's learner, 26M env steps
#: per stage, the three-cable glove), the documented comparison; both search the references' grasps.
PRESETS = {
    "demo": PipelineConfig(
        transfer_steps=0, manipulation_steps=147_456, glove_steps=4_096, manipulation_from_prior=False, n_envs=16,
        tracking=dataclasses.replace(TASKS["residual"].tracking, curriculum=dataclasses.replace(
            TASKS["residual"].tracking.curriculum, duration_steps=75_000))),
    "paper": with_task(PipelineConfig(
        name="paper", objects=_PAPER_OBJECTS, references="../shared/data/dexycb-subject01", grasp_search=True,
        sequences_per_object=None, prior_objects=PAPER_OBJECTS, prior_steps=800_000, manipulation_steps=600_000, glove_steps=150_000,
        transfer_steps=150_000, trials=30, n_envs=16, checkpoint_every=50_000, eval_every=25_000, small_budget=False),
        "residual-robust"),
    "paper-faithful": dataclasses.replace(with_task(PipelineConfig(
        name="paper-faithful", objects=_PAPER_OBJECTS, references="../shared/data/dexycb-subject01", grasp_search=True,
        prior_objects=PAPER_OBJECTS, prior_steps=26_000_000, manipulation_steps=26_000_000, glove_steps=26_000_000,
        transfer_steps=5_000_000, trials=30, n_envs=16, checkpoint_every=500_000, eval_every=1_000_000,
        small_budget=False), "paper"), tracking=TrackingConfig().with_fields(mount_reach=METHOD_GRASP.mount_reach)),
}


def load_config(name_or_file: str) -> PipelineConfig:
    """A preset (:data:`PRESETS`) or a YAML file of :class:`PipelineConfig` fields, laid over ``demo`` (over the
    named task's settings instead when its ``task:`` is not the demo's)."""
    if name_or_file in PRESETS:
        return PRESETS[name_or_file]
    path = Path(name_or_file)
    if not path.is_file():
        raise UserError(f"unknown config {name_or_file!r}; give {', '.join(PRESETS)} or a YAML file")
    fields = read_yaml(path) or {}
    task = fields.get("task", PRESETS["demo"].task) if isinstance(fields, dict) else PRESETS["demo"].task
    if task not in TASKS:
        raise UserError(f"{path}: task: unknown task {task!r}; give one of {', '.join(TASKS)}")
    base = PRESETS["demo"] if task == PRESETS["demo"].task else with_task(PRESETS["demo"], task)
    return from_dict(PipelineConfig, fields, base=base, source=str(path))


def load_run_config(name_or_file: str, budget_scale: float = 1.0, objects: tuple[str, ...] = (),
                    references: str | Path | None = None) -> PipelineConfig:
    """``exoglove run``'s config: :func:`load_config` of ``name_or_file`` with every training budget and the trial
    count multiplied by ``budget_scale``, its objects replaced by ``objects`` (when any) and its reference source
    by the folder ``references`` (when given)."""
    config = load_config(name_or_file).scaled(budget_scale)
    if objects:
        config = dataclasses.replace(config, objects=tuple(objects))
    if references is not None:
        config = dataclasses.replace(config, references=str(references))
    return config


def is_recording_of(path: Path, name: str) -> bool:
    """Whether the file ``path`` is a recording (``ycb-<object>-<sequence>.npz``) or reference (``<object>-…``) of the
    object ``name``."""
    return f"-{name}-" in path.name or path.name.startswith(name)


def reference_files(config: PipelineConfig) -> list[Path]:
    folder = Path(config.references)
    wanted = set(config.objects) | set(config.prior_objects)
    return sorted(p for p in folder.glob("*.npz") if any(is_recording_of(p, o) for o in wanted))


def validate(config: PipelineConfig, out: Path) -> Impairment:
    """Check everything a stage will need; raises ``ValueError`` naming what is wrong and what is valid."""
    for name in config.objects + config.prior_objects:
        check_object_name(name)
    if not config.objects:
        raise UserError("the config names no objects")
    if config.references != "synthetic":
        folder = Path(config.references)
        if not folder.is_dir():
            raise UserError(f"reference folder {folder} does not exist; give a folder of DexYCB-derived files "
                             "(exoglove data fetch dexycb-subject01) or references: synthetic")
        files = reference_files(config)
        missing = [o for o in config.objects if not any(o in p.name for p in files)]
        if missing:
            raise UserError(f"{folder} has no reference files for {', '.join(missing)}")
    if config.grasp_settings is not None:
        _check_grasp_settings(config)
    if config.grasp_search:
        _check_grasp_search(config)
    impairment = load_impairment(config.impairment)
    check_writable_folder(out)
    return impairment


def _check_grasp_settings(config: PipelineConfig) -> None:
    """The grasp settings load, and every reference they build is solved for the task's mount reach."""
    if not config.executable_grasps:
        raise UserError("grasp_settings needs executable_grasps: true")
    for where, grasp in load_grasp_settings(config.grasp_settings).configs():
        if grasp.mount_reach != config.tracking.scene.mount_reach:
            raise UserError(f"grasp_settings {config.grasp_settings}: {where} solves grasps for mount_reach "
                            f"{grasp.mount_reach!r} but tracking.scene.mount_reach is {config.tracking.scene.mount_reach!r}; set them alike")


def _check_grasp_search(config: PipelineConfig) -> None:
    """Searched grasps need executable grasps, no fixed table, and the task's mount reach to be theirs."""
    if not config.executable_grasps or config.grasp_settings is not None:
        raise UserError("grasp_search needs executable_grasps: true and no grasp_settings (a fixed table is not searched)")
    if config.tracking.scene.mount_reach != METHOD_GRASP.mount_reach:
        raise UserError(f"grasp_search solves grasps for mount_reach {METHOD_GRASP.mount_reach!r} but tracking.scene.mount_reach "
                        f"is {config.tracking.scene.mount_reach!r}; set tracking.scene.mount_reach: {METHOD_GRASP.mount_reach}")
