"""A pedestrian IMU simulator (numpy only) that writes the RoNIN dataset layout. SYNTHETIC data.

Model, in order:
1. A walk plan per subject: straight walks and turns of many radii at 0.3-1.8 m/s, speed
   changes, standing, sitting, short backward and sideways walks, turns on the spot and a little
   running. Commands are piecewise constant and smoothed with Gaussian kernels, so the body's
   acceleration stays human. The body heading follows the walking direction, except when
   stepping backward (heading = direction + 180 deg) or sideways (+-90 deg).
2. Gait, per subject (height, cadence, bounce, sway, arm swing): step frequency tied to speed;
   the chest bounces at the step frequency, surges forward and sways sideways at the stride
   frequency; a second harmonic sharpens the heel strikes; running raises cadence and bounce.
3. Phone placements, changed within a sequence every 20-90 s with a 1.5 s blend (picking the
   phone up, putting it away): ``reading`` (in front of the chest, screen tilted up, held in
   portrait or either landscape grip, the hand's yaw wandering), ``swing`` (in a swinging hand:
   a pendulum at the stride frequency, screen in or out), ``pocket`` (front trouser pocket,
   following the thigh, any of four ways round and twisted about the thigh), ``bag`` (lagging
   the body, jiggling, any orientation, slowly turning as the bag's contents shift) and ``body``
   (fixed to the torso, any way round). Every placement draws its grip afresh, so each time the
   phone is put away or picked up its yaw relative to the body changes: this is what makes the
   heading hard (a device heading aligned on the first seconds is soon wrong).
4. Sensors at ``rate_hz``: specific force (gravity included) and angular rate in the device frame
   from the exact motion, with per-device scale error, bias, gyro bias random walk and white
   noise; a game-rotation-vector orientation with an arbitrary yaw origin and a slow yaw drift
   (10-20 deg over 10 minutes, the paper's figure for Android's game rotation vector).
5. A walk longer than ``SEGMENT_S`` (10 minutes) is made as consecutive segments, each made,
   written and dropped in turn (``simulate_segments``, ``write_walk``): memory stays one
   segment's. The walker stands still for 3 s on either side of a join, where position,
   direction, sensor biases and drifts carry on and the phone is re-gripped with the usual blend.
6. Ground truth as the RoNIN dataset has it: the body-mounted tracker's position and orientation
   (``pose/tango_pos``, ``pose/tango_ori``, tracker mounted with a small yaw to the body), the
   body heading (``pose/body_heading``), and ``info.json`` with the calibration (gyro bias and
   accelerometer bias/scale, as measured, i.e. with small errors) and the alignments.

The package: ``config`` (Subject, SimConfig, SimSequence), ``walk`` (the plan), ``placements``
(the phone's pose per placement), ``sequence`` (``simulate_walk``: sensors and ground truth),
``dataset`` (writers, whole or piece by piece), ``rotations`` (scipy ``Rotation`` helpers), ``signals`` (smoothing).
"""

from ronin_cli.simulate.config import MOTIONS, PLACEMENTS, SimConfig, SimSequence, Subject
from ronin_cli.simulate.dataset import DatasetSplit, simulate_dataset, write_sequence, write_walk
from ronin_cli.simulate.rotations import body_angular_rate
from ronin_cli.simulate.sequence import SEGMENT_S, simulate_segments, simulate_walk

__all__ = ["MOTIONS", "PLACEMENTS", "SEGMENT_S", "DatasetSplit", "SimConfig", "SimSequence", "Subject",
           "body_angular_rate", "simulate_dataset", "simulate_segments", "simulate_walk", "write_sequence",
           "write_walk"]
