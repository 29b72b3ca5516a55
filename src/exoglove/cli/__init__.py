"""The ``exoglove`` command line: typed configs, one dataclass per command (tyro), each calling a library function;
the commands live by kind in :mod:`~exoglove.cli.reference`, :mod:`~exoglove.cli.train`,
:mod:`~exoglove.cli.evaluate` and :mod:`~exoglove.cli.tools`."""

from __future__ import annotations

import logging
import sys
from typing import Annotated, Union

import tyro

from exoglove.cli.evaluate import Evaluate, FigureCommands, Run, Sweep
from exoglove.cli.reference import DataCommands, ReferenceCheck, ReferenceCommands, ReferenceImport
from exoglove.cli.tools import BenchCommands, BenchTrain, GloveCommands
from exoglove.cli.train import TrainCommands, TrainGlove, TrainManipulation, TrainPrior
from exoglove.cli.typed import TYPED_FIELDS, typed_fields
from exoglove.errors import UserError

__all__ = ["BenchTrain", "Command", "Evaluate", "ReferenceCheck", "ReferenceImport", "Run", "Sweep", "TrainGlove",
           "TrainManipulation", "TrainPrior", "main"]


Command = Union[
    Annotated[Run, tyro.conf.subcommand("run")],
    Annotated[Sweep, tyro.conf.subcommand("sweep")],
    Annotated[ReferenceCommands, tyro.conf.subcommand("reference")],
    Annotated[DataCommands, tyro.conf.subcommand("data")],
    Annotated[TrainCommands, tyro.conf.subcommand("train")],
    Annotated[Evaluate, tyro.conf.subcommand("evaluate")],
    Annotated[BenchCommands, tyro.conf.subcommand("bench")],
    Annotated[GloveCommands, tyro.conf.subcommand("glove")],
    Annotated[FigureCommands, tyro.conf.subcommand("figures")],
]


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``exoglove``: a user error (:class:`exoglove.errors.UserError`) prints one line
    and exits with status 2; anything else is a bug and shows its traceback (status 1)."""
    group = tyro.cli(Command, args=argv, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes))
    TYPED_FIELDS.set(typed_fields(sys.argv[1:] if argv is None else argv))
    command = group
    while hasattr(command, "command"):
        command = command.command
    logging.basicConfig(level=logging.WARNING, format="exoglove: warning: %(message)s")
    try:
        command.run()
    except UserError as error:
        print(f"exoglove: error: {error}", file=sys.stderr)
        sys.exit(2)
    except Exception:
        print("exoglove: internal error (a bug: please report it with the traceback below)", file=sys.stderr)
        raise
