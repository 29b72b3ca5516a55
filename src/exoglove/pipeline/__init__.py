"""``exoglove run``: reference -> prior -> manipulation -> impairment -> glove -> evaluation -> report.

Every stage writes its outputs under the run folder and a ``stage.json`` with a key of its inputs and
settings; a stage whose key is unchanged is skipped, a training stage that was interrupted resumes
from its newest checkpoint. All settings are checked before the first stage starts, and nothing is
written when they are wrong. :mod:`~exoglove.pipeline.config` holds what a run does,
:mod:`~exoglove.pipeline.stages` how a stage runs, :mod:`~exoglove.pipeline.run` the stages in order,
:mod:`~exoglove.pipeline.models` the report of committed models.
"""

from exoglove.pipeline.config import PRESETS, PipelineConfig, load_config, load_run_config, validate, with_task
from exoglove.pipeline.models import run_from_models, run_job
from exoglove.pipeline.run import describe_plan, run_pipeline
from exoglove.pipeline.stages import stage_run_config

__all__ = ["PRESETS", "PipelineConfig", "describe_plan", "load_config", "load_run_config", "run_from_models", "run_job",
           "run_pipeline", "stage_run_config", "validate", "with_task"]
