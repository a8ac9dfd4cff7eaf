"""The contract a ronin ONNX model carries in its ``metadata_props``: one type, written by export,
read by the runtime, built by tests.

Every key is prefixed ``ronin.``; values are strings in the file. ``ModelMetadata.from_props``
validates what the runtime relies on (and bounds what a model may make it allocate); a
violation is a :class:`ValueError` with the reason, which the loader turns into a one-line
:class:`~ronin_cli.errors.ModelError` naming the file.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from ronin_cli.choices import FRAMES, TASKS, TIMINGS
from ronin_cli.core.input_frames import CHANNELS

PREFIX = "ronin."
CHANNEL_UNITS = ("rad/s", "rad/s", "rad/s", "m/s^2", "m/s^2", "m/s^2")
REQUIRED_KEYS = ("task", "architecture", "sample_rate_hz", "window", "stride", "channels", "frame",
                 "output_timing", "version", "training_data")
# Bounds on what a model's metadata may make the runtime allocate or do.
RATE_RANGE_HZ = (1.0, 2000.0)
MAX_DIRECTION_SPAN_S = 3600.0
MAX_SPEED_FLOOR = 1.5           # of the step speed
MAX_WINDOW = 100_000


@dataclass(frozen=True)
class ModelMetadata:
    task: str                      # velocity | heading | polar
    architecture: str
    sample_rate_hz: float
    window: int                    # frames per input window
    stride: int                    # default frames between window starts
    frame: str                     # hacf | device_heading | device_heading_flip | device
    output_timing: str             # window_mean | per_frame
    version: str
    training_data: str
    channels: tuple[str, ...] = CHANNELS
    channel_units: tuple[str, ...] = CHANNEL_UNITS
    output_units: str = ""
    parameters: int | None = None
    orientation: str = ""          # the orientation source the training features used
    # The walking-direction fusion this model was measured best with (``core.direction``, seconds;
    # None: not set, the runtime uses the network's own direction).
    direction_span_s: float | None = None
    # The step-counting speed floor (``core.speed_floor``: a fraction of the step speed; None or 0: off).
    speed_floor: float | None = None
    # ``log_var``: the graph has a second output ``velocity_log_var`` (B, 2), each velocity
    # component's log-variance (m/s)^2 in the output frame (``ronin_export.covariance_head``).
    covariance: str = ""
    extra: tuple[tuple[str, str], ...] = ()   # any other ronin.* key, kept as read

    def to_props(self) -> dict[str, str]:
        """``{"ronin.key": "value"}`` for ``metadata_props``."""
        values = asdict(self)
        extra = dict(values.pop("extra"))
        props = {}
        for key, value in values.items():
            if value is None or value == "":
                continue
            if isinstance(value, (tuple, list)):
                value = ",".join(value)
            elif isinstance(value, float):
                value = f"{value:g}"
            props[PREFIX + key] = str(value)
        props.update({PREFIX + k: v for k, v in extra.items()})
        return props

    @classmethod
    def from_props(cls, props: dict[str, str]) -> ModelMetadata:
        """Parse and validate ``ronin.*`` props (other keys ignored); ValueError says what is wrong."""
        meta = {k[len(PREFIX):]: v for k, v in props.items() if k.startswith(PREFIX)}
        missing = [k for k in REQUIRED_KEYS if k not in meta]
        if missing:
            raise ValueError(f"metadata lacks {', '.join(PREFIX + k for k in missing)}")
        try:
            rate, window, stride = float(meta["sample_rate_hz"]), int(meta["window"]), int(meta["stride"])
        except ValueError:
            raise ValueError("sample_rate_hz / window / stride are not numbers") from None
        if not (RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]):  # also false for NaN
            raise ValueError(f"sample_rate_hz {meta['sample_rate_hz']} is outside "
                             f"{RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} Hz")
        if not 1 <= window <= MAX_WINDOW:
            raise ValueError(f"window {window} is outside 1-{MAX_WINDOW} frames")
        if not 1 <= stride <= window:
            raise ValueError(f"stride {stride} is outside 1-{window} (the window)")
        channels = tuple(c.strip() for c in meta["channels"].split(","))
        if channels != CHANNELS:
            raise ValueError(f"channels {','.join(channels)} (supported: {','.join(CHANNELS)})")
        for key, allowed in (("task", TASKS), ("output_timing", TIMINGS), ("frame", FRAMES)):
            if meta[key] not in allowed:
                raise ValueError(f"{key} '{meta[key]}' (supported: {', '.join(allowed)})")
        if meta["frame"] in ("device_heading", "device_heading_flip") and meta["task"] != "velocity":
            raise ValueError(f"frame '{meta['frame']}' is defined for velocity models only")
        if (meta["task"] == "polar") != (meta["frame"] == "device"):
            raise ValueError("task 'polar' goes with frame 'device', and only it")
        if meta["task"] == "polar" and meta["output_timing"] != "window_mean":
            raise ValueError("a polar model gives one output per window (output_timing 'window_mean')")
        covariance = meta.get("covariance", "")
        if covariance not in ("", "log_var"):
            raise ValueError(f"covariance '{covariance}' (supported: log_var)")
        if covariance and (meta["task"] != "velocity" or meta["output_timing"] != "window_mean"):
            raise ValueError("a covariance output is defined for window-mean velocity models only")
        span = _velocity_setting(meta, "direction_span_s", MAX_DIRECTION_SPAN_S, " s")
        floor = _velocity_setting(meta, "speed_floor", MAX_SPEED_FLOOR, "")
        known = {f.name for f in fields(cls)}
        parameters = meta.get("parameters")
        return cls(
            task=meta["task"], architecture=meta["architecture"], sample_rate_hz=rate, window=window,
            stride=stride, frame=meta["frame"], output_timing=meta["output_timing"],
            version=meta["version"], training_data=meta["training_data"], channels=channels,
            channel_units=tuple(c.strip() for c in meta.get("channel_units", ",".join(CHANNEL_UNITS)).split(",")),
            output_units=meta.get("output_units", ""),
            parameters=int(parameters) if parameters and parameters.isdigit() else None,
            orientation=meta.get("orientation", ""), direction_span_s=span, speed_floor=floor, covariance=covariance,
            extra=tuple(sorted((k, v) for k, v in meta.items() if k not in known)))


def _velocity_setting(meta: dict[str, str], key: str, upper: float, unit: str) -> float | None:
    """A velocity model's optional runtime setting in 0..``upper`` (None when absent); ValueError otherwise."""
    if key not in meta:
        return None
    try:
        value = float(meta[key])
    except ValueError:
        raise ValueError(f"{key} is not a number") from None
    if not 0.0 <= value <= upper:  # also false for NaN
        raise ValueError(f"{key} {meta[key]} is outside 0-{upper:g}{unit}")
    if meta["task"] != "velocity":
        raise ValueError(f"{key} is defined for velocity models only")
    return value
