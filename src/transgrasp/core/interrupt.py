"""A stop request (SIGTERM) that the long loops honour at safe points, so no unit finished after it is kept.

The CLI's SIGTERM handler calls :func:`request_stop` and raises :class:`TerminatedError` where the
main thread happens to be. That exception does not always arrive: C code that calls back into Python
can swallow it or turn it into another error (numpy's comparisons do; a ``ValueError`` handler may then
recover from it). So the loops of ``synth``, ``train`` and ``trials`` call :func:`check_stop` before they
keep a unit (write a sample, save a checkpoint, record a trial): a unit computed while the stop arrived
may be wrong, and it is dropped rather than kept; the rerun computes it again.
"""

from __future__ import annotations

__all__ = ["TerminatedError", "check_stop", "clear_stop", "request_stop", "stop_requested"]


class TerminatedError(BaseException):
    """A stop was requested (SIGTERM: ``kill``, a scheduler's stop or pre-emption).

    A ``BaseException``, as ``KeyboardInterrupt`` is, so no ``except Exception`` swallows it and every
    ``finally`` on the way out runs (the atomic writers remove their temporary files).
    """


_stop_requested = False


def request_stop() -> None:
    """Ask the running command to stop (called from a signal handler: sets a flag, nothing else)."""
    global _stop_requested
    _stop_requested = True


def stop_requested() -> bool:
    """True once :func:`request_stop` was called (and until :func:`clear_stop`)."""
    return _stop_requested


def clear_stop() -> None:
    """Forget a stop request (when a command starts, and in tests)."""
    global _stop_requested
    _stop_requested = False


def check_stop() -> None:
    """Raise :class:`TerminatedError` when a stop was requested; call it before keeping a unit of work."""
    if _stop_requested:
        raise TerminatedError
