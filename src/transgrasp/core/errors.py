"""Exceptions raised at the boundaries where input enters the library.

Every message names the problem *and* the fix, e.g.
``"depth_m looks like millimetres (median 734.0); divide by 1000 or pass depth_unit='mm'"``.
"""

from __future__ import annotations


class TransGraspError(Exception):
    """Base class of all errors raised on purpose by TransGrasp."""


class InputError(TransGraspError, ValueError):
    """User input (array, file, argument) is malformed; the message says how to fix it."""


class FrameMismatchError(TransGraspError, ValueError):
    """Two transforms or point sets in different coordinate frames were combined."""


class CheckpointError(TransGraspError, ValueError):
    """A weights file is missing, unsafe, or does not fit the model it is loaded into."""
