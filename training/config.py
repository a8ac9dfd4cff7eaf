"""One typed config per training run: dataclasses, a TOML file, command-line overrides.

``load_config(path, overrides)`` reads ``[data]``, ``[model]``, ``[optim]`` tables and then
applies ``section.key=value`` overrides (values parsed as TOML literals, so ``optim.lr=3e-4`` and
``model.blocks=[2,2,2,2]`` work). The resolved config is written beside the checkpoints.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from dataclasses import dataclass, field

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ronin_cli.choices import ORIENTATIONS, Task
from ronin_cli.errors import ConfigError
from ronin_training.registry import ARCHITECTURES


@dataclass(frozen=True)
class ModelConfig:
    arch: str = "resnet"            # resnet | lstm | tcn (velocity); heading (body heading LSTM)
    # hacf: the paper's frame (world yaw arbitrary, random yaw in training); device_heading: each
    # window turned so that x is the device's own mean heading (ronin_cli.core.input_frames)
    frame: str = "hacf"
    window: int = 200               # frames per input window (resnet); sequence length (lstm, tcn)
    dropout: float = 0.5            # paper: keep 0.5 (resnet), 0.8 (lstm, tcn)
    # resnet
    base_channels: int = 64
    blocks: tuple[int, ...] = (2, 2, 2, 2)
    fc_units: int = 512
    # "all": dropout after both hidden FC layers; "last": only before the output layer. Dropout
    # feeding a ReLU shifts the activations' mean between training and inference (measured here:
    # eval-mode speeds ~10% low with "all"); before the last, linear layer it is unbiased.
    dropout_placement: str = "all"
    # lstm
    lstm_units: int = 100
    lstm_layers: int = 3
    bilinear_units: int = 30
    # Raw world-frame inputs put gravity (9.8 m/s^2) on acc z, and the bilinear layer squares it
    # (~96): the LSTM's gates start saturated. True: acc -> (acc - g e_z) / 2 m/s^2 inside the
    # model (a constant affine map, so the exported model takes the same inputs).
    input_norm: bool = False
    # ionet (bidirectional LSTM layers and units per direction)
    ionet_layers: int = 2
    ionet_units: int = 128
    # ridi (scikit-learn): window subsampling for the features, random Fourier features
    ridi_subsample: int = 10
    ridi_rff: int = 400
    # tcn
    tcn_channels: tuple[int, ...] = (16, 32, 64, 128, 72, 36)
    tcn_kernel: int = 3


@dataclass(frozen=True)
class DataConfig:
    root: str = ""                                      # dataset folder (required: the config names it)
    train_list: str = ""                                # one sequence name per line
    val_list: str = ""
    rate_hz: float = 100.0                              # OxIOD's own rate: no upsampling
    train_stride: int = 10                              # frames between training windows
    val_stride: int = 20
    orientation: str = "auto"                           # as `ronin predict --orientation`
    target_frame: str = "phone"                         # phone: targets rotated into the phone's world
    max_tilt_residual_deg: float = 35.0                 # skip sequences whose frame fit fails (3 of 58 on OxIOD)
    min_coherence: float = 0.3                          # skip sequences whose labels disagree with the accelerometer
    sync_ground_truth: bool = True                      # remove the ground truth's measured clock lag
    max_sync_lag_s: float = 30.0                        # largest lag searched (OxIOD: up to 26 s)
    cache_dir: str = "runs/cache"
    # A second dataset whose training sequences join the first's (e.g. simulated pocket, bag and
    # swinging walks beside OxIOD's hand-held ones); validation stays on val_list alone.
    mix_root: str = ""
    mix_train_list: str = ""
    # Walks with sparse positions (waypoints: ``training/sparse.py``), trained by their integrated
    # displacements beside the dense labels; ``sparse_val_list`` joins the validation loss.
    sparse_root: str = ""
    sparse_train_list: str = ""
    sparse_val_list: str = ""
    # the sparse traces' orientation source: "device" keeps a magnetometer-referenced one, whose
    # world is the map's to within a few degrees (what optim.sparse_max_yaw_deg relies on)
    sparse_orientation: str = "auto"


@dataclass(frozen=True)
class OptimConfig:
    batch_size: int = 128                               # paper: 128 resnet, 72 lstm/tcn
    lr: float = 1e-4                                    # paper: 1e-4 resnet, 3e-4 lstm/tcn
    weight_decay: float = 0.0
    plateau_factor: float = 0.1                         # paper: 0.1 resnet, 0.75 lstm/tcn
    plateau_patience: int = 10
    epochs: int = 100
    max_minutes: float = 0.0                            # stop (after a checkpoint) past this; 0 = no limit
    steps_per_epoch: int = 0                            # 0 = one pass over the training windows
    seed: int = 0
    grad_clip: float = 0.0                              # clip the gradient norm to this; 0 = no clipping
    random_hacf: bool = True                            # the paper's random horizontal rotation
    mirror: bool = False                                # reflect half the windows (left-right gait)
    tilt_noise_deg: float = 0.0                         # random tilt of the inputs (orientation error)
    # Replay each window's motion s times faster, s log-uniform in [1/speed_augment, speed_augment]
    # (velocity, gyro x s; acceleration less gravity x s^2): other people's pace. 1 = off.
    speed_augment: float = 1.0
    # ... and each window's steps k times longer at the same cadence, k log-uniform in
    # [1/stride_augment, stride_augment] (horizontal acceleration and velocity x k): with
    # speed_augment, a faster walk as people walk one. 1 = off.
    stride_augment: float = 1.0
    # velocity networks: weight each label by its speed's smoothed inverse density to this power
    # (training/speed_balance.py: every pace gets a more even say; 0.5 the square root). Dense
    # windows and sparse-position intervals are balanced each on their own. 0 = off.
    speed_balance: float = 0.0
    # velocity networks' dense loss: "mse" (the paper's) or "split": the speed's squared error plus
    # the direction's (training.train.velocity_error), which does not shorten the output where the
    # direction is uncertain
    velocity_loss: str = "mse"
    # device-heading frame only: this fraction of the windows gets the paper's random yaw instead
    # (so the network keeps using the motion where the phone's heading says little). 0 = off.
    heading_dropout: float = 0.0
    # lstm/tcn: also fit the mean velocity of each of this many equal parts of the loss span
    # (the latent velocity loss only asks the span's sum to match; the runtime may read less of it).
    # 0 = the paper's loss alone.
    latent_parts: int = 0
    min_seq_stride: int = 50                            # lstm/tcn: k random in [50, 150]
    max_seq_stride: int = 150
    # polar (IONet) loss: MSE(delta_l, m) + polar_heading_weight * MSE(delta_psi, rad). A heading
    # error bends every later metre of the path, a length error only its own window.
    polar_heading_weight: float = 10.0
    threads: int = 0                                    # torch threads; 0 = torch's default
    # "bf16": forward and loss under CPU autocast to bfloat16 (weights, gradients and the Adam step
    # stay fp32; validation stays fp32). Faster where the CPU has bf16 instructions (AVX-512 BF16,
    # AMX), slower where it has not. "fp32": off.
    precision: str = "fp32"
    # sparse positions (data.sparse_*): loss = dense + sparse_weight * displacement loss, on
    # sparse_traces random crops of up to sparse_intervals waypoint intervals per step, with
    # windows every sparse_stride frames. 0 = off.
    sparse_weight: float = 0.0
    # "displacement": |R d_j - D_j|^2 / T_j^2 with one fitted yaw per crop; "length": (|d_j| -
    # |D_j|)^2 / T_j^2, blind to the heading (training/sparse.py says why it keeps the speed);
    # "both": their mean; "split": the length loss and the direction's alone (the predicted
    # displacement at the true length), which leaves the speed to the length loss. The fitted yaw
    # is clipped to +-sparse_max_yaw_deg (180: free).
    sparse_loss: str = "displacement"
    sparse_max_yaw_deg: float = 180.0
    # one forward pass for the dense batch and the sparse crops, so that batch normalisation sees
    # both together. Apart (false), the crops are normalised by their own statistics in training
    # and by the running mix at run time: a fit to the traces that does not carry over.
    sparse_joint_batch: bool = True
    sparse_traces: int = 4
    sparse_intervals: int = 3
    sparse_stride: int = 50
    checkpoint_minutes: float = 10.0                    # also checkpoint mid-epoch this often
    keep_epochs: bool = True                            # keep every epoch's weights (for averaging)


@dataclass(frozen=True)
class TrainConfig:
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    out_dir: str = "runs/resnet"


ARCH_DEFAULTS = {name: {"model": a.model_defaults, "optim": a.optim_defaults}
                 for name, a in ARCHITECTURES.items()}

RUN_KEYS = ("out_dir", "init")
PRECISIONS = ("fp32", "bf16")
SPARSE_LOSSES = ("displacement", "length", "both", "split")
VELOCITY_LOSSES = ("mse", "split")


def _typed(value, default, key: str, where: str):
    """``value`` as the type of the field's ``default``; a one-line error naming the key otherwise."""
    def bad(expected: str):
        return ConfigError(f"[{where}] {key} must be {expected}, got {value!r}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad("a number")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, int) and not isinstance(v, bool)
                                                            for v in value):
            raise bad("a list of integers")
        return tuple(value)
    return value


def _build(cls, values: dict, where: str):
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ConfigError(f"unknown key(s) in [{where}]: {', '.join(unknown)} "
                          f"(known: {', '.join(sorted(names))})")
    defaults = cls()
    return cls(**{key: _typed(value, getattr(defaults, key), key, where) for key, value in values.items()})


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare string such as a path


def read_tables(path: str | None) -> dict:
    """The TOML file's tables, ``${VAR}`` in its strings taken from the environment."""
    if not path:
        return {}
    try:
        with open(path, "rb") as handle:
            loaded = tomllib.load(handle)
    except OSError as exc:
        raise ConfigError(f"cannot read the config ({exc.strerror})", path=path) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"is not valid TOML ({exc})", path=path) from None
    return _expand(loaded, path)


def _expand(value, path: str):
    """Strings with ``${OXIOD_DIR}`` and the like: the environment's value, or a one-line error."""
    if isinstance(value, dict):
        return {k: _expand(v, path) for k, v in value.items()}
    if isinstance(value, list):
        return [_expand(v, path) for v in value]
    if isinstance(value, str) and "$" in value:
        expanded = os.path.expandvars(value)
        if "$" in expanded:
            missing = expanded[expanded.index("$"):].split("/")[0].strip("${}")
            raise ConfigError(f"{missing} is not set", path=path,
                              hint=f"export {missing}=/path/to/the/dataset (see docs/training.md)")
        return expanded
    return value


def load_config(path: str | None = None, overrides: tuple[str, ...] = (), arch: str | None = None,
                stage: str | None = None) -> TrainConfig:
    """Defaults (per architecture), then the TOML file, then (for a staged recipe) the tables of
    its stage ``stage``, then ``section.key=value`` overrides."""
    tables: dict[str, dict] = {"data": {}, "model": {}, "optim": {}, "run": {}}
    loaded = read_tables(path)
    stages = loaded.pop("stage", [])
    loaded.pop("simulate", None)
    loaded.pop("export", None)
    unknown = sorted(set(loaded) - set(tables))
    if unknown:
        raise ConfigError(f"unknown table(s) {unknown} (data, model, optim, run, simulate, export, stage)", path=path)
    for key, value in loaded.items():
        tables[key].update(value)
    if stage is not None:
        chosen = [s for s in stages if s.get("name") == stage]
        if not chosen:
            raise ConfigError(f"no stage named {stage!r}", path=path)
        for key, value in chosen[0].items():
            if key in ("name", "take"):
                continue
            if key not in ("data", "model", "optim"):
                raise ConfigError(f"stage {stage!r}: unknown table {key!r} (data, model, optim)", path=path)
            tables[key].update(value)
    for item in overrides:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise ConfigError(f"override {item!r} must look like section.key=value")
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        if section not in tables:
            raise ConfigError(f"unknown section {section!r} in override {item!r}")
        tables[section][name] = _parse_value(value)
    if stage is not None:   # each stage trains in its own folder under the recipe's
        tables["run"]["out_dir"] = os.path.join(str(tables["run"].get("out_dir", "runs/run")), stage)
    unknown_run = sorted(set(tables["run"]) - set(RUN_KEYS))
    if unknown_run:
        raise ConfigError(f"unknown key(s) in [run]: {', '.join(unknown_run)} (known: {', '.join(RUN_KEYS)})")
    if not isinstance(tables["run"].get("out_dir", ""), str):
        raise ConfigError(f"[run] out_dir must be a string, got {tables['run']['out_dir']!r}")
    arch = arch or tables["model"].get("arch", "resnet")
    if arch not in ARCH_DEFAULTS:
        raise ConfigError(f"unknown architecture {arch!r} ({', '.join(ARCH_DEFAULTS)})")
    tables["model"]["arch"] = arch
    defaults = ARCH_DEFAULTS.get(arch, {})
    model_values = {**defaults.get("model", {}), **tables["model"]}
    optim_values = {**defaults.get("optim", {}), **tables["optim"]}
    config = TrainConfig(
        data=_build(DataConfig, tables["data"], "data"),
        model=_build(ModelConfig, model_values, "model"),
        optim=_build(OptimConfig, optim_values, "optim"),
        out_dir=tables["run"].get("out_dir", f"runs/{arch}"),
    )
    check_frame(config.model)
    check_latent_parts(config)
    for key in ("orientation", "sparse_orientation"):
        if getattr(config.data, key) not in ORIENTATIONS:
            raise ConfigError(f"[data] {key} must be one of {', '.join(ORIENTATIONS)}, "
                              f"got {getattr(config.data, key)!r}")
    if not 0.0 <= config.optim.sparse_max_yaw_deg <= 180.0:
        raise ConfigError(f"[optim] sparse_max_yaw_deg must be between 0 and 180, "
                          f"got {config.optim.sparse_max_yaw_deg}")
    if config.optim.sparse_weight > 0 and config.optim.sparse_joint_batch and config.optim.latent_parts:
        raise ConfigError("[optim] sparse_joint_batch does not take latent_parts (the sparse loss uses the mean)",
                          hint="Set optim.sparse_joint_batch = false")
    if config.optim.sparse_loss not in SPARSE_LOSSES:
        raise ConfigError(f"[optim] sparse_loss must be one of {', '.join(SPARSE_LOSSES)}, "
                          f"got {config.optim.sparse_loss!r}")
    if config.optim.velocity_loss not in VELOCITY_LOSSES:
        raise ConfigError(f"[optim] velocity_loss must be one of {', '.join(VELOCITY_LOSSES)}, "
                          f"got {config.optim.velocity_loss!r}")
    if config.optim.precision not in PRECISIONS:
        raise ConfigError(f"[optim] precision must be one of {', '.join(PRECISIONS)}, got {config.optim.precision!r}")
    if not 0.0 <= config.optim.speed_balance <= 2.0:
        raise ConfigError(f"[optim] speed_balance must be between 0 (off) and 2, got {config.optim.speed_balance}")
    if ARCHITECTURES[config.model.arch].task != Task.VELOCITY:
        if config.optim.speed_balance > 0:
            raise ConfigError(f"[optim] speed_balance weights velocity labels; {config.model.arch!r} predicts none",
                              hint="Set optim.speed_balance = 0 (off)")
        if config.optim.velocity_loss != "mse":
            raise ConfigError(f"[optim] velocity_loss is a velocity network's loss; {config.model.arch!r} predicts "
                              "no velocity", hint='Set optim.velocity_loss = "mse"')
    if max(config.optim.speed_augment, config.optim.stride_augment) > 1.0 and \
            not ARCHITECTURES[config.model.arch].speed_augment:
        supported = ", ".join(a.name for a in ARCHITECTURES.values() if a.speed_augment)
        raise ConfigError(f"[optim] speed_augment is not implemented for {config.model.arch!r} "
                          f"(only for {supported}: velocity networks whose loss spans the whole window)",
                          hint="Set optim.speed_augment = 1 (off)")
    return config


def check_latent_parts(config: TrainConfig) -> None:
    """``optim.latent_parts`` applies to per-frame sequence models only, and each part needs frames."""
    parts = config.optim.latent_parts
    if parts == 0:
        return
    if not ARCHITECTURES[config.model.arch].sequence:
        raise ConfigError(f"[optim] latent_parts is for the per-frame sequence models (lstm, tcn), "
                          f"not {config.model.arch!r}")
    if not 2 <= parts <= config.model.window // 2:
        raise ConfigError(f"[optim] latent_parts must be 0 (off) or between 2 and half the window "
                          f"({config.model.window // 2}), got {parts}")


def check_frame(model: ModelConfig) -> None:
    """The frame must be one the runtime knows and one the architecture is defined in (its
    registry entry's ``frames``: IONet reads raw device-frame windows, RIDI its stabilised frame)."""
    from ronin_cli.choices import FRAMES

    if model.frame not in FRAMES:
        raise ConfigError(f"[model] frame must be one of {', '.join(FRAMES)}, got {model.frame!r}")
    allowed = ARCHITECTURES[model.arch].frames
    if model.frame not in allowed:
        raise ConfigError(f"[model] frame {model.frame!r} does not fit arch {model.arch!r} "
                          f"(it takes {', '.join(repr(f) for f in allowed)})")


def config_to_dict(config: TrainConfig) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(config)))


def config_from_dict(values: dict) -> TrainConfig:
    return TrainConfig(data=_build(DataConfig, values["data"], "data"),
                       model=_build(ModelConfig, values["model"], "model"),
                       optim=_build(OptimConfig, values["optim"], "optim"),
                       out_dir=values.get("out_dir", "runs/model"))


def apply_optim_overrides(config: TrainConfig, overrides: tuple[str, ...]) -> TrainConfig:
    """``optim.key=value`` overrides on an existing config (a resumed run's own): the run's time
    limit, threads, epochs... The data and the model of a resumed run cannot change."""
    values = config_to_dict(config)
    for item in overrides:
        key, _, value = item.partition("=")
        section, _, name = key.partition(".")
        if not value or section != "optim" or not name:
            raise ConfigError(f"a resumed run takes only optim.key=value overrides, not {item!r}")
        values["optim"][name] = _parse_value(value)
    return config_from_dict(values)


def to_toml(config: TrainConfig) -> str:
    """The resolved config as TOML (the tables load_config reads)."""
    values = config_to_dict(config)
    lines = ["[run]", f"out_dir = {json.dumps(values['out_dir'])}"]
    for section in ("data", "model", "optim"):
        lines += ["", f"[{section}]"]
        for key, value in values[section].items():
            lines.append(f"{key} = {json.dumps(value)}")
    return "\n".join(lines) + "\n"
