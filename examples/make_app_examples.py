"""Write the example walk (examples/synthetic_walk.csv, SYNTHETIC) in the phone apps' layouts.

    python examples/make_app_examples.py

Writes examples/sensor_logger_android.zip, examples/sensor_logger_ios.zip and
examples/phyphox.zip (the first 60 s, stamped from a 2023 UNIX time). Never real people's
recordings.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.phyphox import write_phyphox  # noqa: E402
from ronin_cli.io.sensor_logger import write_sensor_logger  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    walk = read_log(os.path.join(HERE, "synthetic_walk.csv"))
    keep = walk.time_s <= 60.0
    walk = replace(walk, t0_s=1_700_000_000.0, time_s=walk.time_s[keep], gyro_rad_s=walk.gyro_rad_s[keep],
                   acc_m_s2=walk.acc_m_s2[keep], quat_wxyz=walk.quat_wxyz[keep])
    for platform in ("android", "ios"):
        print(write_sensor_logger(walk, os.path.join(HERE, f"sensor_logger_{platform}.zip"), platform,
                                  total_acceleration=True))
    print(write_phyphox(walk, os.path.join(HERE, "phyphox.zip")))


if __name__ == "__main__":
    main()
