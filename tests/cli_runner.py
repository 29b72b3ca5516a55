"""``exoglove ARGS`` run by the CLI's own entry point in the test's process (what the installed ``exoglove`` script
calls), its exit status and output captured as a subprocess's would be: a process per call spends ~5 s importing
torch, MuJoCo and MyoSuite. ``tests/test_cli.py::test_figure_commands_draw_learning_curves_and_fig5`` runs the
installed script itself."""

import contextlib
import io
import logging
import subprocess
import sys
import traceback
from pathlib import Path

from exoglove.cli import main

EXOGLOVE = str(Path(sys.executable).with_name("exoglove"))


def exoglove(*args, check: bool = False) -> subprocess.CompletedProcess:
    """Run ``exoglove ARGS`` here; with ``check``, a non-zero exit raises ``subprocess.CalledProcessError`` (with the
    output) as ``subprocess.run(..., check=True)`` does."""
    out, err = io.StringIO(), io.StringIO()
    logging.root.handlers.clear()  # main's logging.basicConfig then writes its warnings to this call's stderr
    status = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main([str(arg) for arg in args])
        except SystemExit as exit_:
            status = exit_.code if isinstance(exit_.code, int) else int(exit_.code is not None)
        except Exception:  # an internal error: main printed its line, the traceback follows as the script's would
            traceback.print_exc()
            status = 1
    result = subprocess.CompletedProcess([EXOGLOVE, *map(str, args)], status, out.getvalue(), err.getvalue())
    if check:
        result.check_returncode()
    return result
