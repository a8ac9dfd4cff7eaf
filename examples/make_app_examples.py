"""Write the example walk (examples/synthetic_walk.csv, SYNTHETIC) in the phone apps' layouts.

    python examples/make_app_examples.py

Writes examples/sensor_logger_android.zip, examples/sensor_logger_ios.zip, examples/phyphox.zip,
examples/getsensordata_logfile.txt (with POSI waypoints every 10 s) and
examples/sensor_logger_Location.csv (1 Hz GPS fixes of the walk's ground truth, also inside both
Sensor Logger zips) and
examples/sensorlog_ios.csv (the iOS app SensorLog's CSV, device motion and the same GPS fixes in
its location columns): the first 60 s,
stamped from a 2023 UNIX time. SYNTHETIC, never real people's recordings.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ronin_cli.imulog import GroundTruth  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.getsensordata import write_getsensordata  # noqa: E402
from ronin_cli.io.gps import latlon_to_east_north_m  # noqa: E402
from ronin_cli.io.phyphox import write_phyphox  # noqa: E402
from ronin_cli.io.sensor_logger import write_sensor_logger  # noqa: E402
from ronin_cli.io.sensorlog import write_sensorlog  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    walk = read_log(os.path.join(HERE, "synthetic_walk"))     # the same walk, with its ground truth
    keep = walk.time_s <= 60.0
    gt = walk.ground_truth
    gt = GroundTruth(time_s=gt.time_s[keep], pos_m=gt.pos_m[keep])
    walk = replace(walk, t0_s=1_700_000_000.0, time_s=walk.time_s[keep], gyro_rad_s=walk.gyro_rad_s[keep],
                   acc_m_s2=walk.acc_m_s2[keep], quat_wxyz=walk.quat_wxyz[keep], mag_uT=None, ground_truth=gt)
    print(write_phyphox(walk, os.path.join(HERE, "phyphox.zip")))
    print(write_getsensordata(walk, os.path.join(HERE, "getsensordata_logfile.txt"),
                              waypoints_s=np.arange(0.0, 60.0, 10.0)))
    # GPS fixes at 1 Hz around a point in Oxford, 4 m accuracy, on the log's clock
    lat0, lon0 = 51.7520, -1.2577
    per_mdeg = latlon_to_east_north_m(np.array([lat0, lat0 + 1e-3]), np.array([lon0, lon0 + 1e-3]))[1]
    t = gt.time_s[::100]
    east, north = gt.pos_m[::100, 0], gt.pos_m[::100, 1]
    location = pd.DataFrame({"time": np.round((walk.t0_s + t) * 1e9).astype(np.int64), "seconds_elapsed": t,
                             "latitude": lat0 + north / per_mdeg[1] * 1e-3,
                             "longitude": lon0 + east / per_mdeg[0] * 1e-3, "altitude": 70.0,
                             "horizontalAccuracy": 4.0})
    for platform in ("android", "ios"):       # the recordings carry the same fixes as Location.csv
        print(write_sensor_logger(walk, os.path.join(HERE, f"sensor_logger_{platform}.zip"), platform,
                                  total_acceleration=True, location=location))
    path = os.path.join(HERE, "sensor_logger_Location.csv")
    location.to_csv(path, index=False, float_format="%.9f")
    print(path)
    fixes = (walk.t0_s + t, location["latitude"].to_numpy(), location["longitude"].to_numpy())
    print(write_sensorlog(walk, os.path.join(HERE, "sensorlog_ios.csv"), gps=fixes))


if __name__ == "__main__":
    main()
