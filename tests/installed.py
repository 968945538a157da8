"""The installed ``tamp`` command, for the tests that run it as a user does.

Those tests prove what only a real process can (exit 0 from the console script, exit 141 for a
closed standard output), so a missing command is a failure, not a skip. An environment that
installs the library without its console script may set ``TAMP_ALLOW_NO_COMMAND=1`` to skip
them instead (docs/reliability.md, "What the test suite may skip").
"""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path

import pytest

ALLOW_NO_COMMAND = "TAMP_ALLOW_NO_COMMAND"


def tamp_command() -> Path:
    """The ``tamp`` script of the environment running the tests: next to ``sys.executable``
    (``.venv/bin``), or in the environment's scripts folder (``sysconfig``), which differ when
    the interpreter is a symlink resolved elsewhere. Fails the test when there is none, unless
    ``TAMP_ALLOW_NO_COMMAND=1``; then skips it."""
    candidates = dict.fromkeys(
        [Path(sys.executable).with_name("tamp"), Path(sysconfig.get_path("scripts")) / "tamp"]
    )
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    where = " or ".join(map(str, candidates))
    message = (
        f"no tamp command at {where}: `pip install -e .` (or `make install`) installs it; "
        f"{ALLOW_NO_COMMAND}=1 skips the tests that run it"
    )
    if os.environ.get(ALLOW_NO_COMMAND) == "1":
        pytest.skip(message)
    pytest.fail(message, pytrace=False)
