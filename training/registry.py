"""Every network the toolkit trains and exports, in one table.

Adding a network is one entry here plus its module: how to build it, what it predicts, how its
output is timed, its default window and training settings (the paper's where it gives them),
how it is exported, and how training samples its windows. This module imports no torch (configs
read it); the builders import their module when called.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Architecture:
    name: str
    task: str                       # velocity | heading | polar
    output_timing: str              # window_mean: (B, 2) per window; per_frame: (B, T, 2)
    build: Callable[[Any], Any]     # ModelConfig -> torch.nn.Module
    model_defaults: dict = field(default_factory=dict)
    optim_defaults: dict = field(default_factory=dict)
    # A callable (state dict of the trained module, ModelConfig) -> module to export, when the
    # exported graph differs from the trained one (the ResNet as height-1 2-D convolutions).
    export_form: Callable[[Any, Any], Any] | None = None
    # How the exported output is timed when it differs from training's: the LSTM exports its
    # integration layer (the window's mean velocity, what the latent velocity loss trains).
    export_timing: str | None = None
    random_sequence_stride: bool = False   # per-frame sequence models: windows every k frames, k random
    validation_batch: int = 64
    speed_augment: bool = False            # supports the window-replay speed augmentation
    target_span_attr: str | None = None    # loss over the model's last N frames (TCN: receptive field)
    trainer: str = "torch"                 # torch: training.train; sklearn: training.ridi (no torch)
    frames: tuple[str, ...] = ("hacf", "device_heading", "device_heading_flip")   # the input frames it takes

    @property
    def sequence(self) -> bool:
        return self.output_timing == "per_frame"

    @property
    def exported_timing(self) -> str:
        return self.export_timing or self.output_timing


def _resnet(config):
    from ronin_training.models import RoninResNet

    return RoninResNet(config)


def _resnet_2d(state, config):
    from ronin_training.models import RoninResNet, resnet_state_1d_to_2d

    flat = RoninResNet(config, dims=2)
    flat.load_state_dict(resnet_state_1d_to_2d(state))
    return flat


def _lstm(config):
    from ronin_training.models import RoninLSTM

    return RoninLSTM(config)


def _lstm_window_mean(state, config):
    """The trained LSTM with its integration layer: (B, 6, T) -> (B, 2), the mean of its T per-frame
    vectors. The latent velocity loss trains exactly that mean (over 400 frames); on OxIOD val the
    last quarter's per-frame vectors, which a per-frame reading integrates, have 3.4x the mean's
    squared error."""
    from ronin_training.models import RoninLSTM, WindowMeanOutput

    net = RoninLSTM(config)
    net.load_state_dict(state)
    return WindowMeanOutput(net)


def _ionet(config):
    from ronin_training.models import IONet

    return IONet(config)


def _tcn(config):
    from ronin_training.models import RoninTCN

    return RoninTCN(config)


ARCHITECTURES: dict[str, Architecture] = {a.name: a for a in (
    Architecture("resnet", "velocity", "window_mean", _resnet,
                 {"window": 200, "dropout": 0.5}, {"batch_size": 128, "lr": 1e-4, "plateau_factor": 0.1},
                 export_form=_resnet_2d, validation_batch=512, speed_augment=True),
    # the edge model: the same ResNet, 24 base channels (64 in the paper's) and a 128-unit head
    Architecture("resnet_light", "velocity", "window_mean", _resnet,
                 {"window": 200, "dropout": 0.5, "base_channels": 24, "fc_units": 128},
                 {"batch_size": 128, "lr": 1e-4, "plateau_factor": 0.1},
                 export_form=_resnet_2d, validation_batch=512, speed_augment=True),
    Architecture("lstm", "velocity", "per_frame", _lstm,
                 {"window": 400, "dropout": 0.2}, {"batch_size": 72, "lr": 3e-4, "plateau_factor": 0.75},
                 export_form=_lstm_window_mean, export_timing="window_mean", random_sequence_stride=True,
                 speed_augment=True),   # its loss spans the whole window, as the replay's targets do
    Architecture("tcn", "velocity", "per_frame", _tcn,
                 {"window": 400, "dropout": 0.2}, {"batch_size": 72, "lr": 3e-4, "plateau_factor": 0.75},
                 random_sequence_stride=True, target_span_attr="receptive_field"),
    # the body-heading network: the LSTM without the integration layer, (sin, cos) per frame;
    # the paper unrolls it over 1,000 steps
    # the competing method IONet: raw device-frame windows, one polar displacement each
    Architecture("ionet", "polar", "window_mean", _ionet,
                 {"window": 200, "dropout": 0.25, "frame": "device"},
                 {"batch_size": 128, "lr": 1e-3, "plateau_factor": 0.5, "plateau_patience": 4,
                  "random_hacf": False}, validation_batch=512, frames=("device",)),
    # the competing method RIDI: placement classifier + per-placement SVR, scikit-learn
    Architecture("ridi", "velocity", "window_mean", lambda config: None,
                 {"window": 200, "frame": "device_heading"}, {}, trainer="sklearn", frames=("device_heading",)),
    Architecture("heading", "heading", "per_frame", _lstm,
                 {"window": 1000, "dropout": 0.2}, {"batch_size": 32, "lr": 3e-4, "plateau_factor": 0.75},
                 frames=("hacf",)),
)}


def architecture(name: str) -> Architecture:
    """The registry entry of ``name``; a ConfigError listing the known ones otherwise."""
    from ronin_cli.errors import ConfigError

    if name not in ARCHITECTURES:
        raise ConfigError(f"unknown architecture {name!r} ({', '.join(ARCHITECTURES)})")
    return ARCHITECTURES[name]
