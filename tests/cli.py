"""The project's commands run in the test process.

:func:`run_module` runs ``python -m MODULE ARGS`` in this process, as the interpreter does
(``runpy``: the module executed as ``__main__``, so Hydra finds its config as from the shell),
in the directory ``cwd``, and returns what a subprocess would (exit status, stdout, stderr), so that a test of what a run writes does not
pay the imports of a new interpreter each time (≈ 9 s on 2 cores). What only a shell shows
keeps its subprocess tests: a bad choice answered without a traceback
(``tests/test_train.py``), signals, Hydra's multirun launchers.
"""

from __future__ import annotations

import contextlib
import io
import os
import runpy
import sys
import warnings
from typing import NamedTuple


class Result(NamedTuple):
    returncode: int
    stdout: str
    stderr: str


def run_module(module: str, args, cwd) -> Result:
    """``python -m module ARGS`` in ``cwd``, in this process, its output captured; a
    ``SystemExit`` becomes the exit status (its message on stderr, as the interpreter prints
    it)."""
    out, err = io.StringIO(), io.StringIO()
    old_cwd, old_argv = os.getcwd(), sys.argv
    code = 0
    os.chdir(cwd)
    sys.argv = [module, *map(str, args)]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                with warnings.catch_warnings():  # runpy's note that this process imported it before
                    warnings.filterwarnings("ignore", "'.*' found in sys.modules", RuntimeWarning)
                    runpy.run_module(module, run_name="__main__", alter_sys=True)
            except SystemExit as e:
                if isinstance(e.code, int) or e.code is None:
                    code = e.code or 0
                else:
                    print(e.code, file=sys.stderr)
                    code = 1
    finally:
        os.chdir(old_cwd)
        sys.argv = old_argv
    return Result(code, out.getvalue(), err.getvalue())


def train(args, cwd, check: bool = True) -> Result:
    """``python -m tsloco.train ARGS`` in ``cwd``, in this process; ``check``: a non-zero exit
    fails the test with the run's output."""
    r = run_module("tsloco.train", args, cwd)
    if check and r.returncode != 0:
        raise AssertionError(f"train failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r
