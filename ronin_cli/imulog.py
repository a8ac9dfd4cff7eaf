"""The one structure every reader returns, and the ground truth that may travel with it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

GRAVITY_M_S2 = 9.80665
# A clock past this (1973) is UNIX time; a recording's own clock (experiment, since boot) starts near 0.
UNIX_AFTER_S = 1e8


@dataclass(frozen=True)
class GroundTruth:
    """Ground-truth motion on the log's own clock.

    Attributes:
        time_s: (M,) float64 seconds since the log's t0 (same clock as ``ImuLog.time_s``).
        pos_m: (M, 3) float64 positions in metres, world frame of the ground-truth system, z up.
        quat_wxyz: (M, 4) orientation of the tracked body (tracker -> ground-truth world), or None.
        heading_rad: (M,) body heading in the ground-truth world frame, or None.
        phone_world_yaw_rad: the recorded yaw (rad) taking ground-truth-world vectors into the
            world of the log's own orientation (``quat_wxyz``), when the recording knows it (this
            project's simulator writes it to ``info.json`` as ``yaw_offset_rad``), else None.
        notes: facts about how it was read, carried into the evaluation's notes.
        origin_latlon: where on the Earth ``pos_m``'s east-north metres start (GPS and other
            geographic ground truths), else None.
    """

    time_s: np.ndarray
    pos_m: np.ndarray
    quat_wxyz: np.ndarray | None = None
    heading_rad: np.ndarray | None = None
    phone_world_yaw_rad: float | None = None
    notes: tuple[str, ...] = ()      # how it was read (GPS accuracy, waypoints...), for reports
    origin_latlon: tuple[float, float] | None = None   # (lat, lon) deg of pos_m's origin, for GPS
    sigma_m: np.ndarray | None = None   # (M,) standard deviation per horizontal axis, m (GPS: from its accuracy)


# A reader that finds the ground truth beside a log unusable keeps the log (``predict`` needs only
# the IMU) and says why in a note starting with this; ``evaluate`` repeats it when it needs one.
GT_UNUSABLE = "ground truth unusable: "


@dataclass(frozen=True)
class ImuLog:
    """A phone IMU recording in SI units.

    Attributes:
        source: the file or folder it was read from (for messages).
        format: the reader that produced it (``ronin-csv``, ``ronin-hdf5``, ``oxiod``...).
        t0_s: absolute time of the first sample, seconds (0.0 when the file has no clock).
        time_s: (N,) float64 seconds since t0, strictly increasing.
        gyro_rad_s: (N, 3) angular rate, rad/s, device frame.
        acc_m_s2: (N, 3) specific force including gravity (Android convention: +g up when at rest),
            m/s^2, device frame.
        quat_wxyz: (N, 4) device orientation, device -> gravity-aligned world (z up, yaw arbitrary),
            or None when the log has none.
        mag_uT: (N, 3) magnetic field in the device frame, microtesla, or None.
        ground_truth: optional :class:`GroundTruth`.
        notes: human-readable facts about how the log was read (shown in reports).
    """

    source: str
    format: str
    t0_s: float
    time_s: np.ndarray
    gyro_rad_s: np.ndarray
    acc_m_s2: np.ndarray
    quat_wxyz: np.ndarray | None = None
    mag_uT: np.ndarray | None = None
    ground_truth: GroundTruth | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_frames(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0]) if self.n_frames else 0.0

    @property
    def rate_hz(self) -> float:
        """Nominal sample rate: the inverse of the median sample interval."""
        if self.n_frames < 2:
            return 0.0
        return float(1.0 / np.median(np.diff(self.time_s)))

    def ground_truth_problem(self) -> str | None:
        """Why the ground truth beside this log could not be used, when a reader said so."""
        return next((n[len(GT_UNUSABLE):] for n in self.notes if n.startswith(GT_UNUSABLE)), None)

    def with_notes(self, *notes: str) -> ImuLog:
        return replace(self, notes=self.notes + tuple(notes))
