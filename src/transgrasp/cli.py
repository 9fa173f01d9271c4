"""``transgrasp`` command line: a thin layer over the library.

Each module in :mod:`transgrasp.commands` adds one sub-command (or a group) by
defining ``register(subparsers)``; the parser is assembled from them at call
time, so nothing is imported until a command runs.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType

from transgrasp import __version__
from transgrasp.core.errors import TransGraspError
from transgrasp.core.interrupt import TerminatedError, clear_stop, request_stop, stop_requested


def build_parser() -> argparse.ArgumentParser:
    import transgrasp.commands as commands

    parser = argparse.ArgumentParser(
        prog="transgrasp",
        description="Safe grasps of transparent labware from one RGB-D frame (TransGraspNet).",
    )
    parser.add_argument("--version", action="version", version=f"transgrasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"transgrasp.commands.{info.name}")
        module.register(sub)
    return parser


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (multi-line messages, e.g. YAML parser errors, are joined)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _ignore_signal(signum: int, frame: FrameType | None) -> None:
    """A second SIGTERM while the first one unwinds is ignored, so the clean-up is not cut short."""


class _DropSwallowedStop(logging.Filter):
    """Drops log records that carry our own stop (SIGTERM's :class:`TerminatedError`, Ctrl-C's KeyboardInterrupt).

    Some libraries catch ``BaseException`` and log it with its traceback before carrying on (trimesh's sparse
    fallback in ``weighted_vertex_normals``); the stop is honoured all the same (the request flag), so such a
    record is only a traceback where the user must see one line.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not isinstance(exc, TerminatedError | KeyboardInterrupt)


_DROP_SWALLOWED_STOP = _DropSwallowedStop()


def install_stop_log_filter() -> None:
    """Attach :class:`_DropSwallowedStop` to the handlers a library's warning reaches (the root logger's, and
    logging's last-resort stderr handler when none is configured). Idempotent."""
    for handler in (logging.lastResort, *logging.getLogger().handlers):
        if handler is not None and _DROP_SWALLOWED_STOP not in handler.filters:
            handler.addFilter(_DROP_SWALLOWED_STOP)


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    """SIGTERM: note the stop (the loops check it where C code swallowed the exception), then raise at once."""
    signal.signal(signal.SIGTERM, _ignore_signal)  # a Python handler, not SIG_IGN: spawned workers must not inherit it
    request_stop()
    raise TerminatedError


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; exit codes: 0 done (a refusal included), 2 bad input or usage, 1 a bug, 130 interrupted
    (Ctrl-C, SIGINT), 143 terminated (SIGTERM; 128 + 15, what a shell reports for a process SIGTERM killed).

    User errors are raised as :class:`~transgrasp.core.errors.TransGraspError` where the input
    enters and print one line that names the fix. Anything else is a bug: one line that says so
    (``TRANSGRASP_TRACEBACK=1`` re-raises it with the traceback). An interrupted or terminated command prints
    one line (no traceback) and leaves only complete files: every output is written atomically, and the
    long-running commands (``synth``, ``train``, ``trials``) keep their finished work for a rerun to resume
    (the line says how: a command's ``resume_hint`` default). Any error raised after a SIGTERM counts as
    the termination (C code may turn the signal's exception into another one, see :mod:`transgrasp.core.interrupt`).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    stage = getattr(args, f"{args.command}_command", None)
    name = f"transgrasp {args.command}" + (f" {stage}" if stage else "")
    hint = getattr(args, "resume_hint", None)
    install_stop_log_filter()
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    clear_stop()
    terminated = f"{name}: terminated (SIGTERM)" + (f"; {hint}" if hint else "")
    try:
        return int(args.func(args) or 0)
    except TransGraspError as exc:
        if stop_requested():
            print(terminated, file=sys.stderr)
            return 143
        print(f"{name}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted" + (f"; {hint}" if hint else ""), file=sys.stderr)
        return 130
    except TerminatedError:
        print(terminated, file=sys.stderr)
        return 143
    except Exception as exc:  # last resort: not a user error (those are TransGraspError), so say it is a bug
        if stop_requested():
            print(terminated, file=sys.stderr)
            return 143
        if os.environ.get("TRANSGRASP_TRACEBACK"):
            raise
        kind = "internal error"
        if isinstance(exc, OSError):  # e.g. a disk that filled up mid-run
            kind = "operating-system error (check paths, permissions and free disk space)"
        print(
            f"{name}: {kind}: {type(exc).__name__}: {one_line(exc)} -- if the input is right this is a bug; "
            "please report it with the command line (TRANSGRASP_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1
    finally:
        clear_stop()
        if in_main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


if __name__ == "__main__":
    raise SystemExit(main())
