"""What every command-line entry point (train.py, eval.py, tools/*.py with Hydra) does around
its ``main``: it works from the project root, so every relative path it is given
(``hydra.run.dir``, ``paths.data_dir``, ``ckpt_path``, ``analysis.run``, ...) means the same
folder under the project root from any working directory, and Ctrl-C ends it with one line
saying what was kept, not a traceback."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from mmlang.files import PROJECT_ROOT

#: The exit status of a process ended by Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED_STATUS = 130


def run_entry_point(main: Callable[[], object]) -> None:
    """Call ``main`` (a ``hydra.main`` function, which reads the command line) from the project
    root; a Ctrl-C prints what the interrupted work left on disk (the message of mmlang's
    ``WorkInterrupted``) and exits with status 130."""
    os.chdir(PROJECT_ROOT)
    try:
        main()
    except KeyboardInterrupt as interrupt:
        print(f"interrupted: {interrupt or 'nothing unfinished was being written'}", file=sys.stderr)
        raise SystemExit(INTERRUPTED_STATUS) from None
