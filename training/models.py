"""The paper's three velocity networks (section 4.2) and the body-heading network.

All take ``imu`` (batch, 6, T): world-frame gyro x,y,z (rad/s) then acceleration x,y,z (m/s^2).

- :class:`RoninResNet`: 1-D ResNet-18 (basic blocks 2,2,2,2 with 64/128/256/512 channels) and a
  fully connected head (512 units), one 2-D mean velocity per window (m/s).
- :class:`RoninLSTM`: a bilinear layer enriches the input, 3 stacked unidirectional LSTMs of 100
  units, per-frame 2-D output.
- :class:`RoninTCN`: 6 residual blocks of dilated causal convolutions (16, 32, 64, 128, 72, 36
  channels, kernel 3, dilations 1..32: receptive field 253 frames), per-frame 2-D output.

- :class:`IONet`: the competing method of Chen et al. (AAAI 2018) as the RoNIN paper evaluates
  it: a 2-layer bidirectional LSTM over raw device-frame IMU, one polar displacement
  (length m, heading change rad) per window (``ronin_cli.core.polar``).

``RoninResNet(dims=2)`` is the same network with every 1-D layer written as its 2-D counterpart
of height 1; export uses it because onnxruntime's fast x86 convolution kernels serve only 2-D
convolutions (DESIGN.md: ~1.8x faster). Its state dict maps from the 1-D one by
:func:`resnet_state_1d_to_2d`.
"""

from __future__ import annotations

import torch
from torch import nn

from ronin_cli.imulog import GRAVITY_M_S2
from ronin_training.config import ModelConfig  # noqa: F401 - it lives with the other configs (no torch)


def _layers(dims: int):
    if dims == 1:
        return nn.Conv1d, nn.BatchNorm1d, nn.MaxPool1d

    def conv(cin, cout, kernel, stride=1, padding=0, bias=True):
        return nn.Conv2d(cin, cout, (1, kernel), (1, stride), (0, padding), bias=bias)

    def pool(kernel, stride, padding):
        return nn.MaxPool2d((1, kernel), (1, stride), (0, padding))

    return conv, nn.BatchNorm2d, pool


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int, dims: int):
        super().__init__()
        conv, bn, _ = _layers(dims)
        self.conv1 = conv(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = bn(cout)
        self.conv2 = conv(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = bn(cout)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(conv(cin, cout, 1, stride, 0, bias=False), bn(cout))

    def forward(self, x):
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


class RoninResNet(nn.Module):
    """(B, 6, window) -> (B, 2) mean velocity over the window, m/s."""

    def __init__(self, config: ModelConfig = ModelConfig(), dims: int = 1):
        super().__init__()
        conv, bn, pool = _layers(dims)
        self.dims = dims
        c = config.base_channels
        self.stem = nn.Sequential(conv(6, c, 7, 2, 3, bias=False), bn(c), nn.ReLU(inplace=True),
                                  pool(3, 2, 1))
        layers, cin = [], c
        for i, count in enumerate(config.blocks):
            cout = c * 2 ** i
            for j in range(count):
                layers.append(BasicBlock(cin, cout, 2 if (j == 0 and i > 0) else 1, dims))
                cin = cout
        self.blocks = nn.Sequential(*layers)
        length = config.window
        for _ in range(2 + len(config.blocks) - 1):  # stem conv, stem pool, strided groups
            length = (length - 1) // 2 + 1
        self.head_conv = nn.Sequential(conv(cin, 128, 1, 1, 0, bias=False), bn(128),
                                       nn.ReLU(inplace=True))
        if config.dropout_placement not in ("all", "last"):
            raise ValueError(f"dropout_placement must be 'all' or 'last', got {config.dropout_placement!r}")
        first_dropout = config.dropout if config.dropout_placement == "all" else 0.0
        self.head = nn.Sequential(
            nn.Linear(128 * length, config.fc_units), nn.ReLU(inplace=True), nn.Dropout(first_dropout),
            nn.Linear(config.fc_units, config.fc_units), nn.ReLU(inplace=True),
            nn.Dropout(config.dropout), nn.Linear(config.fc_units, 2))

    def forward(self, imu):
        x = imu.unsqueeze(2) if self.dims == 2 else imu
        x = self.head_conv(self.blocks(self.stem(x)))
        return self.head(torch.flatten(x, 1))


def resnet_state_1d_to_2d(state: dict) -> dict:
    """Map a 1-D ResNet state dict onto the 2-D (height 1) one: conv kernels gain a unit axis."""
    return {k: (v.unsqueeze(2) if v.ndim == 3 else v) for k, v in state.items()}


class SelfBilinear(nn.Module):
    """``y_k = x^T W_k x + b_k``, the bilinear layer applied to (x, x), written as a linear layer
    on the outer product so that it exports to ONNX (``aten::bilinear`` does not)."""

    def __init__(self, features: int, outputs: int):
        super().__init__()
        bound = 1.0 / features ** 0.5
        self.weight = nn.Parameter(torch.empty(outputs, features * features).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(outputs).uniform_(-bound, bound))

    def forward(self, x):
        outer = (x.unsqueeze(-1) * x.unsqueeze(-2)).flatten(-2)
        return nn.functional.linear(outer, self.weight, self.bias)


class RoninLSTM(nn.Module):
    """(B, 6, T) -> (B, T, 2) per-frame latent velocity, m/s."""

    def __init__(self, config: ModelConfig = ModelConfig(arch="lstm", window=400, dropout=0.2),
                 outputs: int = 2):
        super().__init__()
        self.bilinear = SelfBilinear(6, config.bilinear_units)
        self.lstm = nn.LSTM(6 + config.bilinear_units, config.lstm_units, config.lstm_layers,
                            batch_first=True, dropout=config.dropout)
        self.head = nn.Sequential(nn.Linear(config.lstm_units, config.lstm_units // 2),
                                  nn.ReLU(inplace=True), nn.Dropout(config.dropout),
                                  nn.Linear(config.lstm_units // 2, outputs))
        self.input_norm = config.input_norm
        if self.input_norm:  # buffers only then, so checkpoints without it load unchanged
            self.register_buffer("input_shift", torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, GRAVITY_M_S2]))
            self.register_buffer("input_scale", torch.tensor([1.0, 1.0, 1.0, 0.5, 0.5, 0.5]))

    def forward(self, imu):
        x = imu.transpose(1, 2)  # (B, T, 6)
        if self.input_norm:
            x = (x - self.input_shift) * self.input_scale
        x = torch.cat([x, self.bilinear(x)], dim=2)
        out, _ = self.lstm(x)
        return self.head(out)


class WindowMeanOutput(nn.Module):
    """A per-frame sequence model read through its integration layer: (B, 6, T) -> (B, 2), the
    mean of its (B, T, 2) per-frame vectors, i.e. the window's displacement over its duration."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, imu):
        return self.net(imu).mean(dim=1)


class MirrorAverage(nn.Module):
    """A velocity network averaged with its mirror image: (B, 6, T) -> the mean of f(x) and
    M f(M x), M the reflection y -> -y of the world (gyro x and z, acceleration y and velocity y
    change sign, as ``optim.mirror`` trains). Output shape as ``net``'s, (B, 2) or (B, T, 2)."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net
        self.register_buffer("input_sign", torch.tensor([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])[:, None])
        self.register_buffer("output_sign", torch.tensor([1.0, -1.0]))

    def forward(self, imu):
        both = self.net(torch.cat([imu, imu * self.input_sign], dim=0))
        plain, mirrored = both[: imu.shape[0]], both[imu.shape[0]:]
        return 0.5 * (plain + mirrored * self.output_sign)


class CausalBlock(nn.Module):
    def __init__(self, cin: int, cout: int, kernel: int, dilation: int, dropout: float):
        super().__init__()
        self.pad = (kernel - 1) * dilation
        self.conv1 = nn.Conv1d(cin, cout, kernel, dilation=dilation)
        self.conv2 = nn.Conv1d(cout, cout, kernel, dilation=dilation)
        self.drop = nn.Dropout(dropout)
        self.relu = nn.ReLU()
        self.skip = nn.Conv1d(cin, cout, 1) if cin != cout else nn.Identity()

    def forward(self, x):
        out = self.drop(self.relu(self.conv1(nn.functional.pad(x, (self.pad, 0)))))
        out = self.drop(self.relu(self.conv2(nn.functional.pad(out, (self.pad, 0)))))
        return self.relu(out + self.skip(x))


class RoninTCN(nn.Module):
    """(B, 6, T) -> (B, T, 2) per-frame latent velocity, m/s; causal, receptive field 253."""

    def __init__(self, config: ModelConfig = ModelConfig(arch="tcn", window=400, dropout=0.2)):
        super().__init__()
        blocks, cin = [], 6
        for i, cout in enumerate(config.tcn_channels):
            blocks.append(CausalBlock(cin, cout, config.tcn_kernel, 2 ** i, config.dropout))
            cin = cout
        self.blocks = nn.Sequential(*blocks)
        self.out = nn.Conv1d(cin, 2, 1)
        self.receptive_field = 1 + 2 * (config.tcn_kernel - 1) * (2 ** len(config.tcn_channels) - 1)

    def forward(self, imu):
        return self.out(self.blocks(imu)).transpose(1, 2)


class IONet(nn.Module):
    """(B, 6, W) device-frame gyro (rad/s) + acceleration (m/s^2, gravity included) -> (B, 2):
    the window's displacement length (m) and walking-direction change (rad).

    Two bidirectional LSTM layers; the last layer's final forward and backward states feed a
    small fully connected head. The inputs are scaled by constants (acc / 9.8, gyro / 2) inside
    the model, so the exported graph takes raw units.
    """

    def __init__(self, config: ModelConfig = ModelConfig(arch="ionet", frame="device", dropout=0.25)):
        super().__init__()
        units = config.ionet_units
        self.lstm = nn.LSTM(6, units, config.ionet_layers, batch_first=True, bidirectional=True,
                            dropout=config.dropout if config.ionet_layers > 1 else 0.0)
        self.head = nn.Sequential(nn.Linear(2 * units, units), nn.ReLU(inplace=True),
                                  nn.Dropout(config.dropout), nn.Linear(units, 2))
        self.register_buffer("input_scale", torch.tensor([0.5, 0.5, 0.5, 1 / GRAVITY_M_S2,
                                                          1 / GRAVITY_M_S2, 1 / GRAVITY_M_S2]))

    def forward(self, imu):
        x = imu.transpose(1, 2) * self.input_scale  # (B, W, 6)
        _, (h_n, _) = self.lstm(x)
        return self.head(torch.cat([h_n[-2], h_n[-1]], dim=1))  # last layer: forward, backward


def build_model(config: ModelConfig) -> nn.Module:
    """The network of ``config.arch`` (``training.registry``)."""
    from ronin_training.registry import architecture

    return architecture(config.arch).build(config)


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
