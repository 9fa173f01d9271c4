"""SIGTERM inside a command: exit 143 and one line, also when C code turned the signal's exception into another."""

from __future__ import annotations

import contextlib
import os
import signal

import pytest

from transgrasp.cli import main
from transgrasp.core import interrupt


def _command_that_gets(monkeypatch, then):
    """``labware --list`` with its table replaced by: SIGTERM to this process, then ``then()``."""
    import transgrasp.commands.labware as labware

    def rows(rows_density):
        os.kill(os.getpid(), signal.SIGTERM)  # the handler main() installed raises TerminatedError here
        return []

    def swallowed(rows_density):  # as numpy does to an exception raised in a callback: replaced by another
        with contextlib.suppress(interrupt.TerminatedError):
            rows(rows_density)
        return then()

    monkeypatch.setattr(labware, "catalogue_rows", rows if then is None else swallowed)


def test_sigterm_exits_143_with_one_line(monkeypatch, capsys) -> None:
    _command_that_gets(monkeypatch, None)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["labware", "--list"]) == 143
    err = capsys.readouterr().err
    assert err.strip() == "transgrasp labware: terminated (SIGTERM)"
    assert signal.getsignal(signal.SIGTERM) is before and not interrupt.stop_requested()  # all restored


def test_a_swallowed_or_replaced_sigterm_still_ends_the_command(monkeypatch, capsys) -> None:
    def type_error():
        raise TypeError("Cannot compare structured arrays unless they have a common dtype")

    _command_that_gets(monkeypatch, type_error)
    monkeypatch.delenv("TRANSGRASP_TRACEBACK", raising=False)
    assert main(["labware", "--list"]) == 143
    assert capsys.readouterr().err.strip() == "transgrasp labware: terminated (SIGTERM)"

    _command_that_gets(monkeypatch, interrupt.check_stop)  # swallowed, then a loop's safe point
    assert main(["labware", "--list"]) == 143
    assert capsys.readouterr().err.strip() == "transgrasp labware: terminated (SIGTERM)"


def test_check_stop_raises_only_after_a_request() -> None:
    interrupt.clear_stop()
    interrupt.check_stop()
    interrupt.request_stop()
    assert interrupt.stop_requested()
    with pytest.raises(interrupt.TerminatedError):
        interrupt.check_stop()
    interrupt.clear_stop()
    interrupt.check_stop()
