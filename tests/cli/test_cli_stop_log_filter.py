"""A library that swallows our stop and logs it must not print a traceback (SIGTERM ends in one line)."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import logging
from transgrasp.cli import install_stop_log_filter
from transgrasp.core.interrupt import TerminatedError

def log_with(exc):
    # what trimesh.geometry does in its sparse fallback: except BaseException: log.warning(..., exc_info=True)
    try:
        raise exc
    except BaseException:
        logging.getLogger("somelib.geometry").warning("falling back (%s)", type(exc).__name__, exc_info=True)

install_stop_log_filter()
install_stop_log_filter()  # idempotent
log_with(TerminatedError())
log_with(KeyboardInterrupt())
log_with(ValueError("a real problem"))
"""


def test_a_swallowed_stop_is_not_logged_but_other_warnings_are():
    # a fresh interpreter: no logging configured, so warnings go to logging's last-resort stderr handler as in the CLI
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60, check=True)
    assert "TerminatedError" not in proc.stderr and "KeyboardInterrupt" not in proc.stderr
    assert "falling back (ValueError)" in proc.stderr and "ValueError: a real problem" in proc.stderr
    assert proc.stderr.count("Traceback") == 1
