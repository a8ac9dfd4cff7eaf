"""The named choices of the toolkit, in one light module (no numpy, no scipy): the CLI builds its
options from these without importing the machinery behind them, so ``ronin --help`` is instant.

Each is a ``str`` Enum: members compare equal to their values (``Method.PDR == "pdr"``), so
configs and JSON keep plain strings.
"""

from __future__ import annotations

from enum import Enum


class Choice(str, Enum):
    @classmethod
    def values(cls) -> tuple[str, ...]:
        return tuple(member.value for member in cls)

    def __str__(self) -> str:
        return self.value


class Method(Choice):
    MODEL = "model"      # a RoNIN network (ONNX)
    PDR = "pdr"          # step counting along the device heading
    NDI = "ndi"          # naive double integration


class Orientation(Choice):
    AUTO = "auto"        # the log's own while its yaw follows its gyro, else the AHRS
    DEVICE = "device"
    AHRS = "ahrs"
    AHRS_MAG = "ahrs-mag"


class Alignment(Choice):
    FIRST5M = "first5m"
    FIRST5 = "first5"
    FULL = "full"
    NONE = "none"


class Task(Choice):
    VELOCITY = "velocity"
    HEADING = "heading"
    POLAR = "polar"      # IONet: (length m, heading change rad) of each window's displacement


class OutputTiming(Choice):
    WINDOW_MEAN = "window_mean"
    PER_FRAME = "per_frame"


class Frame(Choice):
    HACF = "hacf"
    DEVICE_HEADING = "device_heading"
    # the same, but a window whose phone faces down takes its heading from the flipped device
    # (turned half a turn about its own x axis): defined at every tilt, see core.input_frames
    DEVICE_HEADING_FLIP = "device_heading_flip"
    DEVICE = "device"    # raw device-frame IMU, no orientation (IONet)


class LogFormat(Choice):
    RONIN_CSV = "ronin-csv"
    RONIN_HDF5 = "ronin-hdf5"
    OXIOD = "oxiod"
    SENSOR_LOGGER = "sensor-logger"
    PHYPHOX = "phyphox"
    GETSENSORDATA = "getsensordata"
    SENSORLOG = "sensorlog"
    INDOOR_LOCATION = "indoor-location"


class Placement(Choice):
    """Where the simulator carries the phone (``ronin simulate``)."""
    READING = "reading"  # held in front, screen up, tilted 25-50 deg
    SWING = "swing"      # hanging in the hand of a swinging arm
    POCKET = "pocket"    # upright in a trouser pocket, moving with the thigh
    BAG = "bag"          # loose in a bag at the side
    BODY = "body"        # upright on the body (armband, clip)


METHODS = Method.values()
ORIENTATIONS = Orientation.values()
ALIGN_MODES = Alignment.values()
TASKS = Task.values()
TIMINGS = OutputTiming.values()
FRAMES = Frame.values()
LOG_FORMATS = LogFormat.values()
PLACEMENTS = Placement.values()
