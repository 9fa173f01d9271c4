"""The one training loop, shared by the detector and depth completion.

A network plugs in as a :class:`Task` (model builder, datasets, augmentation,
collate, loss, evaluation); :func:`fit` does everything else: seeding, a
deterministic data order, the optimiser and LR schedule, gradient clipping,
AMP on CUDA, checkpoints (safetensors + trainer state + resolved config),
resume, a ``rich`` progress bar, periodic evaluation and ``torchrun`` DDP.

Determinism: the data order of epoch ``e`` is a permutation seeded by ``(seed, e)``
and each sample's augmentation gets its own generator seeded by
``(seed, e, index)``; checkpoints hold the torch RNG state. A run stopped at a
checkpoint and resumed therefore takes the same steps as an uninterrupted one
(up to floating-point non-determinism of the kernels; exact on CPU).

Interruption: a checkpoint folder appears whole (staged, then renamed) and old ones are
renamed away before they are deleted, so a run killed at any moment (SIGTERM, SIGKILL, a
crash) leaves complete checkpoints only; after a SIGTERM no checkpoint is written at all
(:func:`~transgrasp.core.interrupt.check_stop`). Its rerun removes the staging leftovers, cuts
``metrics.jsonl`` back to the checkpoint it resumes from (the steps after it are run, and
logged, again) and so ends with the files of an uninterrupted run (``elapsed_s`` aside).
"""

from __future__ import annotations

import abc
import contextlib
import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from torch import nn

from transgrasp.checkpoint import (
    CONFIG_NAME,
    STATE_NAME,
    WEIGHTS_NAME,
    checkpoint_dirs,
    latest_checkpoint,
    load_state,
    load_weights,
    resolve_weights_path,
    save_state,
    save_weights,
)
from transgrasp.core.config import to_dict
from transgrasp.core.errors import InputError, TransGraspError
from transgrasp.core.interrupt import check_stop
from transgrasp.core.io import atomic_dir, atomic_write_text, discard_dir, remove_temporaries
from transgrasp.training.config import OptimConfig, TrainConfig
from transgrasp.training.schedule import lr_factor

__all__ = [
    "DistInfo",
    "FitResult",
    "MapDataset",
    "Task",
    "build_optimizer",
    "epoch_batches",
    "fit",
    "init_distributed",
    "move_to_device",
    "resolve_device",
]


@runtime_checkable
class MapDataset(Protocol):
    """What the loop needs of a dataset: ``len()`` and integer indexing (a list, a torch Dataset, a reader)."""

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> Any: ...


def move_to_device(obj: Any, device: torch.device) -> Any:
    """Tensors inside (nested) lists, tuples and dicts moved to ``device``; everything else kept."""
    if isinstance(obj, torch.Tensor):
        return obj.to(device, non_blocking=True)
    if isinstance(obj, Mapping):
        return {k: move_to_device(v, device) for k, v in obj.items()}
    if isinstance(obj, tuple) and hasattr(obj, "_fields"):
        return type(obj)(*(move_to_device(v, device) for v in obj))
    if isinstance(obj, (list, tuple)):
        return type(obj)(move_to_device(v, device) for v in obj)
    return obj


class Task(abc.ABC):
    """What a network gives the loop. Subclass it; override the abstract methods and any defaults.

    The dataset objects only need ``len()`` and integer indexing (map-style). Samples may be anything
    ``augment`` and ``collate`` understand.
    """

    name: str = "task"
    """Short name used in messages and the progress bar (``det``, ``depth``)."""
    find_unused_parameters: bool = False
    """Passed to DDP: set True if some parameters get no gradient in a step."""
    init_widen: tuple[str, ...] = ()
    """Conv weights that ``init_weights`` may hold with fewer input channels than the model (widened with
    zero weights, :func:`~transgrasp.checkpoint.load_weights`); e.g. the RGB-D detector's stem from RGB weights."""

    @abc.abstractmethod
    def build_model(self) -> nn.Module:
        """A freshly initialised network (the loop seeds torch first, moves it to the device)."""

    @abc.abstractmethod
    def train_dataset(self) -> MapDataset:
        """The training samples (map-style: ``len`` and ``[i]``)."""

    @abc.abstractmethod
    def loss(self, model: nn.Module, batch: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Total scalar loss to minimise and its named parts (for logging), from a batch on the device.

        ``model`` may be DDP-wrapped: call it (``model(...)``) rather than its sub-modules.
        """

    def val_dataset(self) -> MapDataset | None:
        """Held-out samples for :meth:`evaluate` (``None`` = no evaluation)."""
        return None

    def augment(self, sample: Any, rng: np.random.Generator) -> Any:
        """A randomly augmented copy of a training sample; must use only ``rng`` for randomness."""
        return sample

    def collate(self, samples: list[Any]) -> Any:
        """Batch a list of (augmented) samples; default: the list itself."""
        return samples

    def to_device(self, batch: Any, device: torch.device) -> Any:
        """Move a collated batch to the device; default: every tensor in nested containers."""
        return move_to_device(batch, device)

    def set_train_mode(self, model: nn.Module) -> None:
        """Put the model in training mode (override to keep e.g. frozen stages' norms in eval)."""
        model.train()

    def evaluate(self, model: nn.Module, dataset: Any, device: torch.device) -> dict[str, float]:
        """Metrics of the (unwrapped, eval-mode, no-grad) model on ``dataset``; default: none."""
        return {}


@dataclass
class FitResult:
    """Outcome of :func:`fit`."""

    step: int
    """Optimiser steps done in total (including those before a resume)."""
    total_steps: int
    """Steps the schedule spans."""
    losses: list[float]
    """Total loss of every step run by this call."""
    evals: list[dict[str, Any]] = field(default_factory=list)
    """``{"step": k, **metrics}`` for every evaluation run by this call."""
    checkpoint: Path | None = None
    """Latest checkpoint folder written."""
    weights: Path | None = None
    """``RUN/model.safetensors`` when training finished, else ``None``."""
    stopped_early: bool = False
    """True when stopped by ``max_minutes`` or ``stop_after_steps`` (resume with ``resume=True``)."""
    elapsed_s: float = 0.0
    """Wall time of this call."""


@dataclass(frozen=True)
class DistInfo:
    """Process-group facts (single process: rank 0 of 1)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    initialised_here: bool = False

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_distributed() -> DistInfo:
    """Join the ``torchrun`` process group when ``WORLD_SIZE > 1`` (NCCL on CUDA, Gloo on CPU); else nothing."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo()
    import torch.distributed as dist

    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    here = False
    if not dist.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        if backend == "nccl":
            torch.cuda.set_device(local_rank)
        dist.init_process_group(backend=backend)
        here = True
    return DistInfo(rank=rank, world_size=world, local_rank=local_rank, initialised_here=here)


def resolve_device(name: str, dist_info: DistInfo) -> torch.device:
    """``auto`` → ``cuda:LOCAL_RANK`` if CUDA is available else ``cpu``; otherwise the named device."""
    if name == "auto":
        return torch.device(f"cuda:{dist_info.local_rank}") if torch.cuda.is_available() else torch.device("cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise InputError(f"train.device={name!r} but CUDA is not available; use device: auto or cpu")
    return torch.device(name)


def build_optimizer(params: list[nn.Parameter], cfg: OptimConfig) -> torch.optim.Optimizer:
    """SGD with momentum or AdamW over the given (trainable) parameters."""
    if not params:
        raise InputError("the model has no trainable parameters (everything frozen?)")
    if cfg.name == "adamw":
        return torch.optim.AdamW(params, lr=cfg.lr, betas=(cfg.betas[0], cfg.betas[1]), weight_decay=cfg.weight_decay)
    return torch.optim.SGD(params, lr=cfg.lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay)


def epoch_batches(
    n: int, batch_size: int, seed: int, epoch: int, rank: int = 0, world_size: int = 1
) -> list[list[int]]:
    """Index batches of one epoch for one process: a ``(seed, epoch)`` permutation, sharded by rank.

    The permutation is padded (repeating its head) to a multiple of ``world_size`` so every
    process runs the same number of steps; the last batch may be short.
    """
    order = np.random.default_rng([seed, epoch]).permutation(n)
    per_rank = math.ceil(n / world_size)
    order = np.resize(order, per_rank * world_size)
    mine = order[rank::world_size].tolist()
    return [mine[i : i + batch_size] for i in range(0, len(mine), batch_size)]


class _Augmented:
    """Dataset view that augments sample ``i`` of epoch ``e`` with a generator seeded by ``(seed, e, i)``."""

    def __init__(
        self, dataset: MapDataset, augment: Callable[[Any, np.random.Generator], Any], seed: int, epoch: int
    ):
        self.dataset, self.augment, self.seed, self.epoch = dataset, augment, seed, epoch

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, i: int) -> Any:
        return self.augment(self.dataset[i], np.random.default_rng([self.seed, self.epoch, int(i)]))


def _write_yaml(data: Mapping[str, Any], path: Path) -> None:
    import yaml

    atomic_write_text(path, yaml.safe_dump(dict(data), sort_keys=False))


def _log(path: Path, row: dict[str, Any]) -> None:
    """Append one JSON line in one ``write``: a killed run leaves whole lines (the kernel finishes a write it began)."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, (json.dumps(row) + "\n").encode())
    finally:
        os.close(fd)


def _row_step(line: str) -> int | None:
    """The step of a ``metrics.jsonl`` line (a log row or ``{"eval": {...}}``); None for a damaged line."""
    try:
        row = json.loads(line)
        return int(row.get("eval", row)["step"])
    except (ValueError, TypeError, KeyError, AttributeError):
        return None


def _trim_metrics(path: Path, step: int) -> None:
    """Keep the rows of steps ``<= step`` (where a run restarts): the rest is logged again as it is run again."""
    if not path.is_file():
        return
    lines = path.read_text().splitlines()
    kept = [x for x in lines if (s := _row_step(x)) is not None and s <= step]
    if kept == lines:
        return
    if kept:
        atomic_write_text(path, "\n".join(kept) + "\n")
    else:
        path.unlink()


def _progress(enabled: bool, name: str) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn(f"[bold]train {name}[/] epoch {{task.fields[epoch]}}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("loss {task.fields[loss]:.4f} lr {task.fields[lr]:.2e}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        disable=not enabled,
    )


def fit(
    task: Task,
    cfg: TrainConfig,
    out_dir: str | Path,
    *,
    run_config: Mapping[str, Any] | None = None,
    resume: bool = False,
    init_weights: str | Path | None = None,
    progress: bool = True,
    stop_after_steps: int = 0,
) -> FitResult:
    """Train ``task``'s network with ``cfg``, writing checkpoints and logs under ``out_dir``.

    Args:
        task: the network, data and loss (see :class:`Task`).
        cfg: loop settings.
        out_dir: run folder (created). Without ``resume`` it must not hold checkpoints yet.
        run_config: the full resolved run config to save as ``config.yaml`` (default: ``{"train": cfg}``).
        resume: continue from the latest checkpoint in ``out_dir`` (weights, optimiser, step, RNG).
        init_weights: weights to start from (file or run folder), e.g. the pre-training run of a
            two-stage protocol; the optimiser and step start fresh. Ignored when resuming. Only the
            task's :attr:`Task.init_widen` weights may differ (fewer input channels, zero-filled).
        progress: show the rich progress bar (rank 0 only).
        stop_after_steps: stop (with a checkpoint) once this many total steps are done, as if
            interrupted; 0 = run to the end.

    Returns:
        :class:`FitResult`. Under ``torchrun`` every rank returns; only rank 0 writes files.
    """
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    if cfg.batch_size < 1:
        raise InputError(f"train.batch_size must be >= 1, got {cfg.batch_size}")
    dist_info = init_distributed()
    device = resolve_device(cfg.device, dist_info)
    use_amp = bool(cfg.amp and device.type == "cuda")
    run_config = dict(run_config) if run_config is not None else {"train": to_dict(cfg)}

    latest = latest_checkpoint(out_dir)
    if latest is not None and not resume:
        raise InputError(f"{out_dir} already holds checkpoints; pass resume=True (--resume) or choose a new folder")
    if dist_info.is_main:
        out_dir.mkdir(parents=True, exist_ok=True)
        for name in (CONFIG_NAME, "metrics.jsonl", WEIGHTS_NAME):  # what a killed run was staging
            remove_temporaries(out_dir, f"{name}.")
        remove_temporaries(out_dir / "checkpoints", "step_")
        _write_yaml(run_config, out_dir / CONFIG_NAME)

    torch.manual_seed(cfg.seed)
    model = task.build_model().to(device)
    train_ds = task.train_dataset()
    n = len(train_ds)
    if n == 0:
        raise InputError(f"{task.name}: the training set is empty; check --data")
    val_ds = task.val_dataset()

    steps_per_epoch = math.ceil(math.ceil(n / dist_info.world_size) / cfg.batch_size)
    total_steps = cfg.max_steps if cfg.max_steps > 0 else cfg.epochs * steps_per_epoch
    if total_steps <= 0:
        raise InputError("train.epochs (or train.max_steps) must be positive")

    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = build_optimizer(params, cfg.optim)
    scaler = torch.amp.GradScaler("cuda") if use_amp else None
    step = 0
    window: dict[str, list[float]] = {}
    if resume and latest is not None:
        load_weights(model, latest / WEIGHTS_NAME, what=f"the {task.name} model of this run")
        state = load_state(latest / STATE_NAME)
        step = int(state["step"])
        window = {k: [float(x) for x in v] for k, v in state.get("log_window", {}).items()}
        optimizer.load_state_dict(state["optimizer"])
        if scaler is not None and "scaler" in state:
            scaler.load_state_dict(state["scaler"])
        torch.set_rng_state(state["torch_rng"])
        if torch.cuda.is_available() and "cuda_rng" in state and device.type == "cuda":
            torch.cuda.set_rng_state(state["cuda_rng"], device)
    elif init_weights is not None:
        load_weights(model, resolve_weights_path(init_weights), what=f"the {task.name} model", widen=task.init_widen)

    train_model: nn.Module = model
    if dist_info.world_size > 1:
        from torch.nn.parallel import DistributedDataParallel

        train_model = DistributedDataParallel(
            model,
            device_ids=[device.index] if device.type == "cuda" else None,
            find_unused_parameters=task.find_unused_parameters,
        )

    metrics_path = out_dir / "metrics.jsonl"
    if dist_info.is_main:
        _trim_metrics(metrics_path, step)
    result = FitResult(step=step, total_steps=total_steps, losses=[])

    def save_checkpoint() -> Path | None:
        check_stop()  # a step run while a stop arrived may be off: the run resumes from the checkpoint before it
        if not dist_info.is_main:
            return None
        ck = out_dir / "checkpoints" / f"step_{step:08d}"
        ck.parent.mkdir(parents=True, exist_ok=True)
        state: dict[str, Any] = {
            "step": step,
            "optimizer": optimizer.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "log_window": window,  # losses since the last metrics row: the resumed run's next row averages them too
        }
        if scaler is not None:
            state["scaler"] = scaler.state_dict()
        if device.type == "cuda":
            state["cuda_rng"] = torch.cuda.get_rng_state(device)
        with atomic_dir(ck) as staging:
            save_weights(model, staging / WEIGHTS_NAME)
            _write_yaml(run_config, staging / CONFIG_NAME)
            save_state(state, staging / STATE_NAME)
        for old in checkpoint_dirs(out_dir)[: -max(cfg.keep_checkpoints, 1)]:
            discard_dir(old)
        result.checkpoint = ck
        return ck

    def run_eval() -> None:
        if val_ds is None or len(val_ds) == 0:
            return
        if dist_info.is_main:
            model.eval()
            with torch.no_grad(), torch.random.fork_rng(devices=[]):
                metrics = task.evaluate(model, val_ds, device)
            task.set_train_mode(model)
            row = {"step": step, **{k: float(v) for k, v in metrics.items()}}
            result.evals.append(row)
            _log(metrics_path, {"eval": row})
        _barrier(dist_info)

    task.set_train_mode(model)
    stopped = False
    with _progress(progress and dist_info.is_main, task.name) as bar:
        bar_id = bar.add_task(
            "train", total=total_steps, completed=step, epoch=step // steps_per_epoch, loss=0.0, lr=0.0
        )
        while step < total_steps and not stopped:
            epoch, offset = divmod(step, steps_per_epoch)
            batches = epoch_batches(n, cfg.batch_size, cfg.seed, epoch, dist_info.rank, dist_info.world_size)
            loader: torch.utils.data.DataLoader[Any] = torch.utils.data.DataLoader(
                _Augmented(train_ds, task.augment, cfg.seed, epoch),  # type: ignore[arg-type]
                batch_sampler=batches[offset:],
                collate_fn=task.collate,
                num_workers=cfg.num_workers,
            )
            if offset:  # resumed mid-epoch: the uninterrupted run drew the loader's seed (one draw of torch's RNG)
                with torch.random.fork_rng(devices=[]):  # at the epoch's start, before the checkpoint saved the RNG
                    epoch_iter = iter(loader)
            else:
                epoch_iter = iter(loader)
            for batch in epoch_iter:
                check_stop()
                lr = cfg.optim.lr * lr_factor(step, total_steps, cfg.schedule)
                for group in optimizer.param_groups:
                    group["lr"] = lr
                batch = task.to_device(batch, device)
                autocast = (
                    torch.autocast(device_type="cuda", dtype=torch.float16) if use_amp else contextlib.nullcontext()
                )
                with autocast:
                    loss, parts = task.loss(train_model, batch)
                loss_value = float(loss.detach())
                if not math.isfinite(loss_value) and scaler is None:
                    raise TransGraspError(
                        f"{task.name}: loss became {loss_value} at step {step} (parts: "
                        f"{ {k: float(v) for k, v in parts.items()} }); lower train.optim.lr or check the data"
                    )
                optimizer.zero_grad(set_to_none=True)
                if scaler is not None:
                    scaler.scale(loss).backward()
                    if cfg.grad_clip_norm > 0:
                        scaler.unscale_(optimizer)
                        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip_norm)
                    scaler.step(optimizer)
                    scaler.update()
                else:
                    loss.backward()
                    if cfg.grad_clip_norm > 0:
                        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip_norm)
                    optimizer.step()
                step += 1
                result.losses.append(loss_value)
                window.setdefault("loss", []).append(loss_value)
                for k, v in parts.items():
                    window.setdefault(k, []).append(float(v.detach()) if isinstance(v, torch.Tensor) else float(v))
                bar.update(bar_id, completed=step, epoch=epoch, loss=loss_value, lr=lr)
                if dist_info.is_main and (step % max(cfg.log_every_steps, 1) == 0 or step == total_steps):
                    row = {"step": step, "epoch": epoch, "lr": lr, **{k: float(np.mean(v)) for k, v in window.items()}}
                    row["elapsed_s"] = time.perf_counter() - t_start
                    _log(metrics_path, row)
                    window = {}
                if cfg.eval_every_steps > 0 and step % cfg.eval_every_steps == 0:
                    run_eval()
                elif cfg.eval_every_steps <= 0 and (step % steps_per_epoch == 0 or step >= total_steps):
                    run_eval()  # the epoch's end, before its checkpoint: a run resumed from that checkpoint has it
                out_of_time = cfg.max_minutes > 0 and time.perf_counter() - t_start > 60.0 * cfg.max_minutes
                interrupted = stop_after_steps > 0 and step >= stop_after_steps
                if step >= total_steps:
                    break
                if out_of_time or interrupted:
                    stopped = True
                    break
                if cfg.checkpoint_every_steps > 0 and step % cfg.checkpoint_every_steps == 0:
                    save_checkpoint()
                    _barrier(dist_info)

    save_checkpoint()
    if not stopped and dist_info.is_main:
        check_stop()
        save_weights(model, out_dir / WEIGHTS_NAME)
        result.weights = out_dir / WEIGHTS_NAME
    _barrier(dist_info)
    if dist_info.initialised_here:
        import torch.distributed as dist

        dist.destroy_process_group()
    result.step = step
    result.stopped_early = stopped
    result.elapsed_s = time.perf_counter() - t_start
    return result


def _barrier(dist_info: DistInfo) -> None:
    if dist_info.world_size > 1:
        import torch.distributed as dist

        dist.barrier()
