"""The training loop: one config, checkpoints that resume, DDP under torchrun.

Reads top to bottom: set up (distributed or not), load data, build model and optimiser, maybe
resume, then epochs of shuffled batches with the paper's random horizontal rotation, a
validation pass, the plateau scheduler, a CSV log line and checkpoints (latest and best).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from ronin_cli.choices import Task
from ronin_cli.errors import ConfigError
from ronin_training.config import TrainConfig, apply_optim_overrides, config_from_dict, config_to_dict, to_toml
from ronin_training.data import WindowBank, load_sequences, part_edges, read_names
from ronin_training.models import build_model, parameter_count
from ronin_training.registry import architecture
from ronin_training.speed_balance import SpeedBalance, fit_speed_balance

CHECKPOINT_FORMAT = 1


@dataclass
class Distributed:
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def setup_distributed() -> Distributed:
    """Join the process group when launched by torchrun (WORLD_SIZE > 1); gloo on CPU."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        dist.init_process_group(backend)
    return Distributed(rank=int(os.environ.get("RANK", "0")), world=world)


def target_span(config: TrainConfig, model: nn.Module) -> int:
    """Frames the loss integrates over: the whole window (resnet, lstm) or the TCN's receptive field."""
    attr = architecture(config.model.arch).target_span_attr
    if attr is not None:
        return min(config.model.window, getattr(model, attr, config.model.window))
    return config.model.window


def random_hacf(x: torch.Tensor, y: torch.Tensor, generator: torch.Generator,
                heading: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
    """Rotate each sample's world frame about z by a random angle: gyro, acceleration and target.

    ``y`` is a velocity (B, 2) or (B, K, 2), or with ``heading`` per-frame (sin h, cos h) pairs (B, T, 2),
    which become (sin(h + a), cos(h + a)).
    """
    angle = torch.rand(x.shape[0], generator=generator) * (2 * math.pi)
    c, s = torch.cos(angle), torch.sin(angle)
    x = x.clone()
    for i in (0, 3):
        a, b = x[:, i].clone(), x[:, i + 1].clone()
        x[:, i] = c[:, None] * a - s[:, None] * b
        x[:, i + 1] = s[:, None] * a + c[:, None] * b
    if heading:
        sin_h, cos_h = y[..., 0], y[..., 1]
        y = torch.stack([sin_h * c[:, None] + cos_h * s[:, None], cos_h * c[:, None] - sin_h * s[:, None]], -1)
        return x, y
    c, s = (v.view(-1, *([1] * (y.ndim - 2))) for v in (c, s))   # y: (B, 2) or (B, K, 2)
    y = torch.stack([c * y[..., 0] - s * y[..., 1], s * y[..., 0] + c * y[..., 1]], dim=-1)
    return x, y


def mirror_and_tilt(x: torch.Tensor, y: torch.Tensor, generator: torch.Generator, mirror: bool,
                    tilt_deg: float, heading: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
    """Augmentations that keep the labels valid.

    mirror: reflect half of the windows across the world x-z plane (y -> -y). Accelerations and
    velocities are vectors (a_y -> -a_y); the angular rate is a pseudovector (w -> -M w, so w_x
    and w_z change sign); a heading h becomes -h. A mirrored walk is a left-right swapped gait, a
    plausible walk of another person.
    tilt_deg: rotate each window's inputs by a random small rotation about a random horizontal
    axis (standard deviation ``tilt_deg``), as an error of the orientation source's gravity
    estimate would; the label is unchanged.
    """
    batch = x.shape[0]
    if mirror:
        flip = torch.rand(batch, generator=generator) < 0.5
        sign = torch.where(flip, -1.0, 1.0)
        x = x.clone()
        x[:, 0] = x[:, 0] * sign[:, None]   # gyro x
        x[:, 2] = x[:, 2] * sign[:, None]   # gyro z
        x[:, 4] = x[:, 4] * sign[:, None]   # acc y
        y = y.clone()
        if heading:
            y[..., 0] = y[..., 0] * sign.view(-1, *([1] * (y.ndim - 2)))  # sin(-h) = -sin h
        else:
            y[..., 1] = y[..., 1] * sign.view(-1, *([1] * (y.ndim - 2)))
    if tilt_deg > 0:
        axis_angle = torch.rand(batch, generator=generator) * (2 * math.pi)
        tilt = torch.randn(batch, generator=generator) * math.radians(tilt_deg)
        kx, ky = torch.cos(axis_angle), torch.sin(axis_angle)
        c, s, v = torch.cos(tilt), torch.sin(tilt), 1 - torch.cos(tilt)
        # Rodrigues' rotation about the horizontal unit axis (kx, ky, 0).
        rot = torch.stack([
            torch.stack([c + kx * kx * v, kx * ky * v, ky * s], -1),
            torch.stack([kx * ky * v, c + ky * ky * v, -kx * s], -1),
            torch.stack([-ky * s, kx * s, c], -1)], -2)  # (B, 3, 3)
        x = torch.cat([torch.einsum("bij,bjt->bit", rot, x[:, :3]),
                       torch.einsum("bij,bjt->bit", rot, x[:, 3:])], dim=1)
    return x, y


def mirror_device(x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Reflect half of the device-frame windows across the device's y-z plane: acceleration
    x -> -x, the angular rate (a pseudovector) y, z -> -y, -z; the walk is mirrored, so its
    length stays and its turn changes sign (polar targets (B, 2))."""
    flip = torch.rand(x.shape[0], generator=generator) < 0.5
    sign = torch.where(flip, -1.0, 1.0)
    x, y = x.clone(), y.clone()
    for channel in (1, 2, 3):  # gyro y, gyro z, acc x
        x[:, channel] = x[:, channel] * sign[:, None]
    y[:, 1] = y[:, 1] * sign
    return x, y


def polar_loss(out: torch.Tensor, target: torch.Tensor, heading_weight: float) -> torch.Tensor:
    """IONet's loss: MSE of the displacement length (m) + weight * MSE of the heading change (rad)."""
    return (nn.functional.mse_loss(out[:, 0], target[:, 0])
            + heading_weight * nn.functional.mse_loss(out[:, 1], target[:, 1]))


MIN_HEADING_SPEED_M_S = 0.1  # paper: update only when the first frame moves faster than this


def heading_loss(out: torch.Tensor, target: torch.Tensor, first_speed: torch.Tensor) -> torch.Tensor:
    """MSE of (sin, cos) plus the normalisation loss |1 - x^2 - y^2|, over the windows whose first
    frame moves faster than 0.1 m/s (the initial heading of a still body is ambiguous). Computed
    on the whole batch with weights, so every DDP rank runs the same graph."""
    weight = (first_speed > MIN_HEADING_SPEED_M_S).float()
    per_window = ((out - target) ** 2).mean(dim=(1, 2)) + (1 - (out ** 2).sum(-1)).abs().mean(dim=1)
    return (per_window * weight).sum() / weight.sum().clamp(min=1.0)


def velocity_inputs(bank: WindowBank, starts: np.ndarray, config: TrainConfig, span: int,
                    generator: torch.Generator | None, speed_replay: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """A velocity task's batch as training sees it: inputs (B, 6, window) and targets (B, 2), or
    (B, 1 + parts, 2) with ``optim.latent_parts``. With ``generator`` every augmentation of the
    config is drawn (speed replay unless ``speed_replay`` is False, random yaw or heading dropout,
    mirror, tilt noise); without it the plain windows."""
    replay = generator is not None and speed_replay
    speed_augment = config.optim.speed_augment if replay else 1.0
    stride_augment = config.optim.stride_augment if replay else 1.0
    parts = config.optim.latent_parts if architecture(config.model.arch).sequence else 0
    if max(speed_augment, stride_augment) > 1.0 and architecture(config.model.arch).speed_augment:
        log_s = (torch.rand(starts.shape[0], generator=generator).numpy() * 2 - 1) * np.log(speed_augment)
        stride = None
        if stride_augment > 1.0:
            stride = np.exp((torch.rand(starts.shape[0], generator=generator).numpy() * 2 - 1) * np.log(stride_augment))
        # with parts, y is (B, 1 + parts, 2): the span's mean velocity, then its parts'
        x, y = (torch.from_numpy(a) for a in bank.stretched_batch(starts, np.exp(log_s), parts=parts, stride=stride))
    else:
        x, y = (torch.from_numpy(a) for a in bank.batch(starts, span))
        if parts:
            y = torch.cat([y[:, None], torch.from_numpy(bank.part_velocities(starts, parts, span))], dim=1)
    if generator is not None:
        if config.model.frame == "hacf":  # the device-heading frame does not depend on the world's yaw
            x, y = random_hacf(x, y, generator)
        elif config.optim.heading_dropout > 0:
            drop = torch.rand(x.shape[0], generator=generator) < config.optim.heading_dropout
            if drop.any():
                x_r, y_r = random_hacf(x[drop], y[drop], generator)
                x, y = x.clone(), y.clone()
                x[drop], y[drop] = x_r, y_r
        x, y = mirror_and_tilt(x, y, generator, config.optim.mirror, config.optim.tilt_noise_deg)
    return x, y


def task_loss(net, bank: WindowBank, starts: np.ndarray, config: TrainConfig, span: int,
              generator: torch.Generator | None, balance: SpeedBalance | None = None) -> torch.Tensor:
    """The training loss of one batch (random HACF when ``generator`` is given); a velocity
    task's windows weighted by ``balance`` (``optim.speed_balance``) when given."""
    if architecture(config.model.arch).task == Task.HEADING:
        x, y, speed = (torch.from_numpy(a) for a in bank.heading_batch(starts))
        if generator is not None:
            x, y = random_hacf(x, y, generator, heading=True)
            x, y = mirror_and_tilt(x, y, generator, config.optim.mirror, config.optim.tilt_noise_deg, True)
        return heading_loss(net(x), y, speed)
    if architecture(config.model.arch).task == Task.POLAR:
        x, y = (torch.from_numpy(a) for a in bank.polar_batch(starts))
        if generator is not None and config.optim.mirror:
            x, y = mirror_device(x, y, generator)
        return polar_loss(net(x), y, config.optim.polar_heading_weight)
    x, y = velocity_inputs(bank, starts, config, span, generator)
    parts = config.optim.latent_parts if architecture(config.model.arch).sequence else 0
    if not parts:
        return mean_velocity_error(predict_mean_velocity(net, x, span), y, balance, kind=config.optim.velocity_loss)
    out = net(x)[:, -span:]                                         # (B, span, 2)
    edges = part_edges(span, parts).tolist()
    part_means = torch.stack([out[:, a:b].mean(dim=1) for a, b in zip(edges[:-1], edges[1:])], dim=1)
    kind = config.optim.velocity_loss
    return mean_velocity_error(out.mean(dim=1), y[:, 0], balance, kind=kind) + \
        mean_velocity_error(part_means, y[:, 1:], balance, y[:, 0], kind)


def velocity_error(pred: torch.Tensor, target: torch.Tensor, kind: str = "mse") -> torch.Tensor:
    """(B, ...) per-velocity squared error of (B, ..., 2) velocities, half the squared norm (the
    mean over the two components, as ``mse_loss``). ``"split"``: the speed's error plus the
    direction's, ``(|p| - |y|)^2 + |y|^2 |p/|p| - y/|y||^2``: the plain error with the true length
    put in for the predicted one in its direction term. The plain error is smallest, where the
    direction is uncertain, for a vector shorter than the speed (the mean of the directions it
    could be); the split one for the speed itself."""
    if kind == "mse":
        return 0.5 * ((pred - target) ** 2).sum(dim=-1)
    speed_pred = torch.sqrt((pred ** 2).sum(dim=-1) + 1e-8)
    speed_true = target.norm(dim=-1)
    direction = pred / speed_pred[..., None] * speed_true[..., None]
    return 0.5 * ((speed_pred - speed_true) ** 2 + ((direction - target) ** 2).sum(dim=-1))


def mean_velocity_error(pred: torch.Tensor, target: torch.Tensor, balance: SpeedBalance | None,
                        mean_velocity: torch.Tensor | None = None, kind: str = "mse") -> torch.Tensor:
    """The mean ``velocity_error`` (``kind``) of (B, ..., 2) velocities, each window weighted by
    ``balance`` at its target speed (the speed of ``mean_velocity`` (B, 2) when given, else of
    ``target``); without ``balance`` the plain mean."""
    per_window = velocity_error(pred.float(), target.float(), kind).reshape(pred.shape[0], -1).mean(dim=1)
    if balance is None:
        return per_window.mean()
    speed = (target if mean_velocity is None else mean_velocity).detach().float().norm(dim=-1)
    weight = torch.from_numpy(balance.weights(speed.cpu().numpy())).to(pred.device)
    return (per_window * weight).sum() / weight.sum()


def training_precision(precision: str):
    """The context a training step's forward and loss run in: CPU autocast to bfloat16 for
    ``"bf16"`` (the backward pass follows the forward's dtypes; parameters stay fp32), else none."""
    if precision == "bf16":
        return torch.autocast("cpu", dtype=torch.bfloat16)
    return contextlib.nullcontext()


def predict_mean_velocity(model: nn.Module, x: torch.Tensor, span: int) -> torch.Tensor:
    """(B, 2): the ResNet's output, or the mean of a sequence model's last ``span`` per-frame
    vectors (the latent velocity loss: their integral must match the displacement)."""
    out = model(x)
    return out if out.ndim == 2 else out[:, -span:].mean(dim=1)


def save_checkpoint(path: str, model, optimizer, scheduler, config: TrainConfig, epoch: int,
                    batch_index: int, step: int, best_val: float) -> None:
    state = {"format": CHECKPOINT_FORMAT, "config": config_to_dict(config),
             "model": model.state_dict(), "optimizer": optimizer.state_dict(),
             "scheduler": scheduler.state_dict(), "epoch": epoch, "batch_index": batch_index,
             "step": step, "best_val": best_val, "parameters": parameter_count(model)}
    tmp = path + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: str) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


def _validate(model, bank: WindowBank, starts: np.ndarray, batch_size: int, span: int,
              config: TrainConfig) -> float:
    model.eval()
    total, count = 0.0, 0
    # the loss of what the runtime reads (the span's mean), comparable across runs with or without parts
    # and the plain error, whatever velocity_loss trains
    config = dataclasses.replace(config, optim=dataclasses.replace(config.optim, latent_parts=0, velocity_loss="mse"))
    with torch.no_grad():
        for begin in range(0, starts.shape[0], batch_size):
            chunk = starts[begin:begin + batch_size]
            total += float(task_loss(model, bank, chunk, config, span, None)) * chunk.shape[0]
            count += chunk.shape[0]
    model.train()
    return total / max(count, 1)


def _usable(bank: WindowBank, starts: np.ndarray, config: TrainConfig) -> np.ndarray:
    """The heading network trains only on windows of sequences that have a body heading."""
    if architecture(config.model.arch).task != Task.HEADING:
        return starts
    return starts[np.isfinite(bank.heading[starts])]


@dataclass
class TrainResult:
    best_checkpoint: str
    model: nn.Module
    epochs_done: int


@dataclass
class Progress:
    """One progress report of the batch loop (``train(progress=...)``)."""

    epoch: int          # 1-based
    epochs: int
    batch: int          # 1-based
    batches: int
    loss: float         # mean of the last 50 batches
    windows_per_s: float

    def line(self) -> str:
        return (f"epoch {self.epoch}/{self.epochs} batch {self.batch}/{self.batches} "
                f"loss {self.loss:.4f} {self.windows_per_s:.0f} windows/s")


def print_progress(report: Progress) -> None:
    """The default progress sink: one updating line on a terminal, one line per report otherwise."""
    tty = sys.stderr.isatty()
    end = "\n" if (not tty or report.batch == report.batches) else ""
    print(("\r" if tty else "") + report.line(), end=end, file=sys.stderr, flush=True)


@dataclass
class TrainingRun:
    """Everything one run holds between its steps (``_setup``, ``_run_epoch``, ``_end_epoch``)."""

    config: TrainConfig
    ddp: Distributed
    model: nn.Module
    net: nn.Module
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.ReduceLROnPlateau
    train_bank: WindowBank
    val_bank: WindowBank
    val_starts: np.ndarray
    span: int
    generator: torch.Generator
    start_epoch: int
    start_batch: int
    step: int
    best_val: float
    began: float
    last_checkpoint: float
    sparse_train: list = dataclasses.field(default_factory=list)   # training.sparse.SparseTrace
    sparse_val: list = dataclasses.field(default_factory=list)
    balance: SpeedBalance | None = None          # optim.speed_balance's dense weights
    sparse_balance: SpeedBalance | None = None   # ... and the sparse intervals' own

    @property
    def latest(self) -> str:
        return os.path.join(self.config.out_dir, "latest.pt")

    @property
    def best(self) -> str:
        return os.path.join(self.config.out_dir, "best.pt")

    @property
    def log_path(self) -> str:
        return os.path.join(self.config.out_dir, "log.csv")


def train(config: TrainConfig, resume: str | None = None, log=print, init: str | None = None,
          resume_overrides: tuple[str, ...] = (),
          progress: Callable[[Progress], None] | None = print_progress,
          command: str | None = None) -> TrainResult:
    """Train per ``config``; returns the best checkpoint's path and the trained model.

    ``resume`` continues a run from its checkpoint (its own config, optimiser and epoch);
    ``init`` starts a new run (this config, a fresh optimiser) from another run's weights.
    ``resume_overrides``: ``optim.key=value`` applied to a resumed run's config (e.g. a new
    ``optim.max_minutes``, counted from this start). ``log`` receives the run's messages (one
    string each), ``progress`` a :class:`Progress` every 50 batches (None: silent); both only on
    the main DDP rank. ``command`` (the command line that started this) is appended to the run
    folder's ``train_command.txt``, so a run folder says how each of its stages was started.
    """
    run = _setup(config, resume, init, log, resume_overrides)
    if command and run.ddp.main:   # only a start that got past the data and model checks is a stage
        with open(os.path.join(run.config.out_dir, "train_command.txt"), "a", encoding="utf-8") as handle:
            handle.write(command + "\n")
    say = log if run.ddp.main else (lambda *_: None)
    report = progress if run.ddp.main else None
    for epoch in range(run.start_epoch, run.config.optim.epochs):
        outcome = _run_epoch(run, epoch, report)
        if outcome is None:   # out of time: checkpointed mid-epoch
            say(f"stopped at the {run.config.optim.max_minutes:g}-minute limit; resume with --resume {run.latest}")
            _finish(run.ddp)
            return TrainResult(run.best, run.model, epoch)
        _end_epoch(run, epoch, *outcome, say)
    _finish(run.ddp)
    return TrainResult(run.best, run.model, run.config.optim.epochs)


def _setup(config: TrainConfig, resume: str | None, init: str | None, log,
           resume_overrides: tuple[str, ...] = ()) -> TrainingRun:
    """Join DDP, load the data, build model and optimiser, restore a checkpoint or initial weights."""
    ddp = setup_distributed()
    if config.optim.threads:
        torch.set_num_threads(config.optim.threads)
    say = log if ddp.main else (lambda *_: None)
    state = None
    if resume:
        state = load_checkpoint(resume)
        config = apply_optim_overrides(config_from_dict(state["config"]), resume_overrides)
        say(f"resuming {resume} at epoch {state['epoch']} batch {state['batch_index']}")
    os.makedirs(config.out_dir, exist_ok=True)
    if ddp.main:
        with open(os.path.join(config.out_dir, "config.toml"), "w", encoding="utf-8") as handle:
            handle.write(to_toml(config))
    for key in ("root", "train_list", "val_list"):
        if not getattr(config.data, key):
            raise ConfigError(f"data.{key} is not set", hint="Name the dataset in the config's [data] table")
    if bool(config.data.mix_root) != bool(config.data.mix_train_list):
        raise ConfigError("data.mix_root and data.mix_train_list go together",
                          hint="Name both the second dataset's folder and its list of training sequences")
    for list_path in (config.data.train_list, config.data.val_list, config.data.mix_train_list):
        if list_path:
            read_names(list_path)   # a missing list fails here, before any data is read
    say(f"loading training sequences from {config.data.root}")
    if ddp.world > 1 and not ddp.main:
        dist.barrier()   # rank 0 prepares the cache first; the others then only read it
    train_seqs = load_sequences(read_names(config.data.train_list), config.data, say)
    if config.data.mix_root:
        say(f"loading mixed-in training sequences from {config.data.mix_root}")
        mixed = load_sequences(read_names(config.data.mix_train_list),
                               dataclasses.replace(config.data, root=config.data.mix_root), say)
        say(f"  {len(mixed)} mixed-in sequences beside {len(train_seqs)}")
        train_seqs = train_seqs + mixed
    val_seqs = load_sequences(read_names(config.data.val_list), config.data, say)
    if ddp.world > 1 and ddp.main:
        dist.barrier()
    window, frame, rate = config.model.window, config.model.frame, config.data.rate_hz
    train_bank, val_bank = WindowBank(train_seqs, window, frame, rate), WindowBank(val_seqs, window, frame, rate)
    sparse_train, sparse_val = _sparse_traces(config, say)

    torch.manual_seed(config.optim.seed)
    model = build_model(config.model)
    span = target_span(config, model)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.optim.lr, weight_decay=config.optim.weight_decay)
    scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(
        optimizer, factor=config.optim.plateau_factor, patience=config.optim.plateau_patience)
    start_epoch, start_batch, step, best_val = 0, 0, 0, float("inf")
    if init is not None and state is None:
        model.load_state_dict(load_checkpoint(init)["model"])
        say(f"weights initialised from {init}")
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        start_epoch, start_batch = state["epoch"], state["batch_index"]
        step, best_val = state["step"], state["best_val"]
    net = nn.parallel.DistributedDataParallel(model) if ddp.world > 1 else model
    say(f"{config.model.arch}: {parameter_count(model):,} parameters; {len(train_seqs)} train / "
        f"{len(val_seqs)} val sequences; {train_bank.features.shape[0]:,} train frames"
        + ("; bf16 autocast" if config.optim.precision == "bf16" else ""))
    run = TrainingRun(config=config, ddp=ddp, model=model, net=net, optimizer=optimizer, scheduler=scheduler,
                      train_bank=train_bank, val_bank=val_bank,
                      val_starts=_usable(val_bank, val_bank.starts(config.data.val_stride), config), span=span,
                      generator=torch.Generator().manual_seed(config.optim.seed + 1000 * ddp.rank),
                      start_epoch=start_epoch, start_batch=start_batch, step=step, best_val=best_val,
                      began=time.time(), last_checkpoint=time.time(), sparse_train=sparse_train,
                      sparse_val=sparse_val, **_speed_balances(config, train_bank, span, sparse_train, say))
    if ddp.main and not os.path.exists(run.log_path):
        with open(run.log_path, "w", newline="", encoding="utf-8") as handle:
            csv.writer(handle).writerow(["epoch", "step", "train_loss", "val_loss", "lr", "seconds",
                                         "windows_per_s"])
    return run


def _speed_balances(config: TrainConfig, bank: WindowBank, span: int, sparse_train: list, say) -> dict:
    """``optim.speed_balance``'s weights: the dense windows' (their targets' speeds at the training
    stride, before any replay) and the sparse intervals' (their waypoints' mean speed), each fitted
    on its own labels; empty when off."""
    alpha = config.optim.speed_balance
    if alpha <= 0:
        return {}
    out = {"balance": fit_speed_balance(bank.target_speed(bank.starts(config.data.train_stride), span), alpha)}
    if sparse_train:
        from ronin_training.sparse import interval_speed_m_s

        out["sparse_balance"] = fit_speed_balance(np.concatenate([interval_speed_m_s(t) for t in sparse_train]), alpha)
    for key, balance in out.items():
        w = balance.weights(np.array([0.5, 1.0, 1.5]))
        say(f"  {key.replace('_', ' ')} {alpha:g}: weight {w[0]:.2f} / {w[1]:.2f} / {w[2]:.2f} at 0.5 / 1.0 / 1.5 m/s")
    return out


def _run_epoch(run: TrainingRun, epoch: int, progress) -> tuple[float, float, int] | None:
    """One epoch of shuffled batches; returns (mean train loss, seconds, windows seen), or None
    when the time limit stopped it (after a checkpoint)."""
    config, ddp = run.config, run.ddp
    rng = np.random.default_rng(config.optim.seed + epoch)  # same on every rank
    arch = architecture(config.model.arch)
    stride_range = ((config.optim.min_seq_stride, config.optim.max_seq_stride)
                    if arch.random_sequence_stride else None)
    starts = _usable(run.train_bank, run.train_bank.starts(config.data.train_stride, rng, stride_range), config)
    starts = starts[rng.permutation(starts.shape[0])]
    per_rank = config.optim.batch_size * ddp.world
    n_batches = starts.shape[0] // per_rank
    if config.optim.steps_per_epoch:
        n_batches = min(n_batches, config.optim.steps_per_epoch)
    augment = run.generator if (config.optim.random_hacf or arch.task == Task.POLAR) else None
    epoch_began, losses, seen = time.time(), [], 0
    for b in range(run.start_batch if epoch == run.start_epoch else 0, n_batches):
        chunk = starts[b * per_rank:(b + 1) * per_rank][ddp.rank::ddp.world]
        with training_precision(config.optim.precision):
            if run.sparse_train:
                loss = _dense_and_sparse_loss(run, chunk, augment, rng)
            else:
                loss = task_loss(run.net, run.train_bank, chunk, config, run.span, augment, run.balance)
        run.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if config.optim.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(run.model.parameters(), config.optim.grad_clip)
        run.optimizer.step()
        run.step += 1
        losses.append(loss.item())
        seen += chunk.shape[0] * ddp.world
        if progress is not None and (b % 50 == 0 or b == n_batches - 1):
            progress(Progress(epoch + 1, config.optim.epochs, b + 1, n_batches, float(np.mean(losses[-50:])),
                              seen / max(time.time() - epoch_began, 1e-9)))
        out_of_time = _agree(ddp, bool(config.optim.max_minutes)
                             and (time.time() - run.began) / 60 > config.optim.max_minutes)
        if ddp.main and (out_of_time or time.time() - run.last_checkpoint > 60 * config.optim.checkpoint_minutes):
            save_checkpoint(run.latest, run.model, run.optimizer, run.scheduler, config, epoch, b + 1, run.step,
                            run.best_val)
            run.last_checkpoint = time.time()
        if out_of_time:
            return None
    train_loss = float(np.mean(losses)) if losses else float("nan")
    return train_loss, time.time() - epoch_began, seen


def _dense_and_sparse_loss(run: TrainingRun, chunk: np.ndarray, augment, rng: np.random.Generator):
    """One step's loss with sparse positions: the dense loss plus ``optim.sparse_weight`` x the
    sparse one on random crops, from one forward pass over both with ``optim.sparse_joint_batch``."""
    from ronin_training.sparse import sample_crops, sparse_loss, sparse_loss_of_outputs, sparse_windows

    config = run.config
    optim = config.optim
    crops = sample_crops(run.sparse_train, optim.sparse_traces, optim.sparse_intervals, rng)
    if not optim.sparse_joint_batch:
        loss = task_loss(run.net, run.train_bank, chunk, config, run.span, augment, run.balance)
        return loss + optim.sparse_weight * sparse_loss(run.net, crops, optim.sparse_loss, optim.sparse_max_yaw_deg,
                                                        run.sparse_balance)
    x, y = velocity_inputs(run.train_bank, chunk, config, run.span, augment)
    out = run.net(torch.cat([x, sparse_windows(crops)]))
    dense = out[:x.shape[0]]
    dense = dense if dense.ndim == 2 else dense[:, -run.span:].mean(dim=1)
    sparse = sparse_loss_of_outputs(out[x.shape[0]:], crops, optim.sparse_loss, optim.sparse_max_yaw_deg,
                                    run.sparse_balance)
    return mean_velocity_error(dense, y, run.balance, kind=optim.velocity_loss) + optim.sparse_weight * sparse


def _end_epoch(run: TrainingRun, epoch: int, train_loss: float, seconds: float, seen: int, say) -> None:
    """Validate, step the plateau scheduler, log the epoch and write the checkpoints."""
    config = run.config
    val_loss = _validate(run.model, run.val_bank, run.val_starts,
                         architecture(config.model.arch).validation_batch, run.span, config)
    if run.sparse_val:
        from ronin_training.sparse import sparse_validation

        sparse_val = sparse_validation(run.model, run.sparse_val, kind=config.optim.sparse_loss,
                                       max_yaw_deg=config.optim.sparse_max_yaw_deg)
        say(f"  validation: dense {val_loss:.4f}, sparse positions {sparse_val:.4f} (m/s)^2")
        val_loss = val_loss + config.optim.sparse_weight * sparse_val
    run.scheduler.step(val_loss)
    lr = run.optimizer.param_groups[0]["lr"]
    if run.ddp.main:
        with open(run.log_path, "a", newline="", encoding="utf-8") as handle:
            csv.writer(handle).writerow([epoch + 1, run.step, f"{train_loss:.6f}", f"{val_loss:.6f}", lr,
                                         f"{seconds:.1f}", f"{seen / max(seconds, 1e-9):.1f}"])
        if val_loss < run.best_val:
            run.best_val = val_loss
            save_checkpoint(run.best, run.model, run.optimizer, run.scheduler, config, epoch + 1, 0, run.step,
                            run.best_val)
        save_checkpoint(run.latest, run.model, run.optimizer, run.scheduler, config, epoch + 1, 0, run.step,
                        run.best_val)
        if config.optim.keep_epochs:
            torch.save({"format": CHECKPOINT_FORMAT, "config": config_to_dict(config),
                        "model": run.model.state_dict(), "epoch": epoch + 1, "val_loss": val_loss},
                       os.path.join(config.out_dir, f"epoch_{epoch + 1:03d}.pt"))
        run.last_checkpoint = time.time()
    say(f"epoch {epoch + 1}: train {train_loss:.4f} val {val_loss:.4f} (best {run.best_val:.4f}) "
        f"lr {lr:.2e} {seconds:.0f} s")


def _sparse_traces(config: TrainConfig, say) -> tuple[list, list]:
    """The sparse-position traces of ``data.sparse_*`` (none unless ``optim.sparse_weight`` > 0)."""
    if config.optim.sparse_weight <= 0:
        return [], []
    if not (config.data.sparse_root and config.data.sparse_train_list):
        raise ConfigError("optim.sparse_weight needs data.sparse_root and data.sparse_train_list")
    if architecture(config.model.arch).task != Task.VELOCITY:
        raise ConfigError("sparse positions train velocity networks only")
    from ronin_training.sparse import load_traces

    args = (config.model.window, config.model.frame, config.data.rate_hz, config.optim.sparse_stride,
            config.data.sparse_orientation)
    say(f"loading sparse-position traces from {config.data.sparse_root}")
    train = load_traces(config.data.sparse_root, read_names(config.data.sparse_train_list), *args, log=say)
    val = (load_traces(config.data.sparse_root, read_names(config.data.sparse_val_list), *args, log=say)
           if config.data.sparse_val_list else [])
    if not train:
        raise ConfigError("no usable sparse-position training traces", path=config.data.sparse_train_list)
    say(f"  {len(train)} training and {len(val)} validation traces, "
        f"{sum(t.dur_s.shape[0] for t in train)} waypoint intervals")
    return train, val


def _agree(ddp: Distributed, flag: bool) -> bool:
    """True on every rank when any rank says so: a stop decided by one rank alone would leave
    the others waiting in an all-reduce."""
    if ddp.world == 1:
        return flag
    value = torch.tensor([1.0 if flag else 0.0])
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item() > 0)


def _finish(ddp: Distributed) -> None:
    if ddp.world > 1 and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()
