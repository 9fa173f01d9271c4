"""Weights and trainer-state files: safetensors for weights, ``weights_only`` torch files for state.

A leaf below ``perception``, ``depth`` and ``training``: it depends only on torch, safetensors and
:mod:`transgrasp.core`, so the inference code of every network loads weights without pulling in the
training loop, and training writes them through the same functions.

Layout of a run folder written by :func:`transgrasp.training.fit`::

    RUN/config.yaml                        resolved run config
    RUN/metrics.jsonl                      one JSON object per log / eval event
    RUN/model.safetensors                  final weights (written at the end)
    RUN/checkpoints/step_00000200/model.safetensors
    RUN/checkpoints/step_00000200/trainer_state.pt   optimiser, step, RNG (tensors and plain data only)
    RUN/checkpoints/step_00000200/config.yaml
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from transgrasp.core.errors import CheckpointError
from transgrasp.core.io import atomic_path

__all__ = [
    "CONFIG_NAME",
    "STATE_NAME",
    "WEIGHTS_NAME",
    "checkpoint_dirs",
    "describe_mismatch",
    "expand_input_channels",
    "latest_checkpoint",
    "load_state",
    "load_weights",
    "read_weights",
    "resolve_weights_path",
    "save_state",
    "save_weights",
]

WEIGHTS_NAME = "model.safetensors"
STATE_NAME = "trainer_state.pt"
CONFIG_NAME = "config.yaml"
_STEP_DIR = re.compile(r"^step_(\d+)$")


def unwrap(model: nn.Module) -> nn.Module:
    """The module inside a DistributedDataParallel / DataParallel wrapper (or the module itself)."""
    return model.module if hasattr(model, "module") and isinstance(model.module, nn.Module) else model


def save_weights(model: nn.Module, path: str | Path) -> None:
    """Write ``model.state_dict()`` to a safetensors file atomically (tensors made contiguous, on CPU)."""
    from safetensors.torch import save_file

    state = {k: v.detach().to("cpu").contiguous() for k, v in unwrap(model).state_dict().items()}
    with atomic_path(path, suffix=".safetensors") as tmp:
        save_file(state, str(tmp))


def read_weights(path: str | Path) -> dict[str, torch.Tensor]:
    """Tensors of a weights file: ``.safetensors``, or a torch file read with ``weights_only=True``.

    A torch file may hold the state dict itself or wrap it as ``{"state_dict": ...}`` /
    ``{"model": ...}``. Nothing is ever unpickled beyond tensors and plain containers.
    A run or checkpoint folder is resolved with :func:`resolve_weights_path`.
    """
    path = Path(path)
    if path.is_dir():
        path = resolve_weights_path(path)
    if not path.is_file():
        raise CheckpointError(f"weights file not found: {path}")
    if path.suffix == ".safetensors":
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        try:
            return dict(load_file(str(path), device="cpu"))
        except (SafetensorError, OSError) as exc:
            raise CheckpointError(f"{path}: not a readable safetensors file ({exc})") from exc
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises UnpicklingError, RuntimeError or EOFError for bad files
        raise CheckpointError(
            f"{path}: cannot be read as a torch weights file with weights_only=True ({type(exc).__name__}: {exc}); "
            "convert it to safetensors or re-save its state_dict"
        ) from exc
    for key in ("state_dict", "model"):
        if isinstance(obj, Mapping) and key in obj and isinstance(obj[key], Mapping):
            obj = obj[key]
    if not isinstance(obj, Mapping) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise CheckpointError(f"{path}: expected a mapping of parameter names to tensors")
    return dict(obj)


def describe_mismatch(
    expected: Mapping[str, torch.Tensor], found: Mapping[str, torch.Tensor], limit: int = 6
) -> list[str]:
    """Human-readable differences between two state dicts (missing, unexpected, shape)."""

    def head(names: list[str]) -> str:
        more = f" … (+{len(names) - limit} more)" if len(names) > limit else ""
        return ", ".join(names[:limit]) + more

    missing = sorted(set(expected) - set(found))
    unexpected = sorted(set(found) - set(expected))
    shape = sorted(
        k for k in set(expected) & set(found) if tuple(expected[k].shape) != tuple(found[k].shape)
    )
    lines = []
    if missing:
        lines.append(f"{len(missing)} key(s) missing from the file: {head(missing)}")
    if unexpected:
        lines.append(f"{len(unexpected)} unexpected key(s) in the file: {head(unexpected)}")
    if shape:
        detail = [f"{k} {tuple(found[k].shape)} vs model {tuple(expected[k].shape)}" for k in shape]
        lines.append(f"{len(shape)} shape mismatch(es): {head(detail)}")
    return lines


def expand_input_channels(weight: torch.Tensor, channels: int) -> torch.Tensor:
    """A conv weight ``(out, in, kh, kw)`` widened to ``channels`` input channels, the new ones zero.

    The first ``in`` input channels keep their weights, so a network whose first conv is widened this way
    computes exactly what it did before, whatever the extra input channels hold (they start with no say).

    Raises:
        CheckpointError: not a 4-D weight, or ``channels`` fewer than it already has.
    """
    if weight.dim() != 4 or channels < weight.shape[1]:
        raise CheckpointError(
            f"cannot widen a weight of shape {tuple(weight.shape)} to {channels} input channels "
            "(expected a conv weight (out, in, kh, kw) with in <= the new count)"
        )
    extra = weight.new_zeros((weight.shape[0], channels - weight.shape[1], *weight.shape[2:]))
    return torch.cat([weight, extra], dim=1)


def _widened(
    state: dict[str, torch.Tensor], expected: Mapping[str, torch.Tensor], widen: tuple[str, ...]
) -> dict[str, torch.Tensor]:
    """``state`` with each ``widen`` key that differs from the model's only by fewer input channels widened."""
    for key in widen:
        if key not in state or key not in expected:
            continue
        have, want = tuple(state[key].shape), tuple(expected[key].shape)
        if have != want and len(have) == len(want) == 4 and have[0] == want[0] and have[2:] == want[2:] \
                and have[1] < want[1]:
            state[key] = expand_input_channels(state[key], want[1])
    return state


def load_weights(
    model: nn.Module,
    path_or_state: str | Path | Mapping[str, torch.Tensor],
    what: str = "",
    widen: tuple[str, ...] = (),
) -> None:
    """Load weights into ``model`` strictly; a mismatch raises :class:`CheckpointError` naming the keys.

    Args:
        model: the module (DDP-wrapped is fine).
        path_or_state: a weights file (see :func:`read_weights`) or a state dict.
        what: a phrase for the message, e.g. ``"the lite full detector"``.
        widen: names of conv weights that may hold fewer input channels in the file than in the model
            (e.g. an RGB detector's first conv loaded into its RGB-D variant): those are widened with zero
            weights (:func:`expand_input_channels`). Only the input-channel dimension may differ, and only
            upward; every other mismatch, of these keys or any other, still raises.
    """
    state = read_weights(path_or_state) if isinstance(path_or_state, (str, Path)) else dict(path_or_state)
    target = unwrap(model)
    expected = target.state_dict()
    state = _widened(state, expected, tuple(widen))
    problems = describe_mismatch(expected, state)
    if problems:
        src = str(path_or_state) if isinstance(path_or_state, (str, Path)) else "the given state dict"
        raise CheckpointError(
            f"{src} does not fit {what or type(target).__name__} (wrong architecture or config?):\n  - "
            + "\n  - ".join(problems)
            + "\nBuild the model with the config saved next to the weights (config.yaml)."
        )
    target.load_state_dict(state, strict=True)


def save_state(state: dict[str, Any], path: str | Path) -> None:
    """Write trainer state (tensors, numbers, strings, lists, dicts only) atomically with ``torch.save``."""
    with atomic_path(path, suffix=".pt") as tmp:
        torch.save(state, tmp)


def load_state(path: str | Path) -> dict[str, Any]:
    """Read trainer state written by :func:`save_state` with ``weights_only=True``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"trainer state not found: {path}")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # see read_weights
        raise CheckpointError(f"{path}: unreadable trainer state ({type(exc).__name__}: {exc})") from exc
    if not isinstance(obj, dict):
        raise CheckpointError(f"{path}: trainer state must be a mapping")
    return obj


def checkpoint_dirs(run_dir: str | Path) -> list[Path]:
    """Complete step checkpoints of a run, oldest first (a folder counts once its weights and state exist)."""
    root = Path(run_dir) / "checkpoints"
    if not root.is_dir():
        return []
    found = []
    for d in root.iterdir():
        m = _STEP_DIR.match(d.name)
        if m and (d / WEIGHTS_NAME).is_file() and (d / STATE_NAME).is_file():
            found.append((int(m.group(1)), d))
    return [d for _, d in sorted(found)]


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest complete checkpoint folder of a run, or ``None``."""
    dirs = checkpoint_dirs(run_dir)
    return dirs[-1] if dirs else None


def resolve_weights_path(path: str | Path) -> Path:
    """A weights file from a path that may be a file, a run folder or a checkpoint folder.

    A run folder gives its final ``model.safetensors`` if training finished, else its latest checkpoint's.
    """
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        if (path / WEIGHTS_NAME).is_file():
            return path / WEIGHTS_NAME
        latest = latest_checkpoint(path)
        if latest is not None:
            return latest / WEIGHTS_NAME
        raise CheckpointError(f"{path} holds no {WEIGHTS_NAME} and no checkpoints/step_* folder")
    raise CheckpointError(f"weights not found: {path}")
