"""``ronin predict a.csv b.csv ... -o OUTDIR/``: many logs, one trajectory file each, on any executor.

Each log is read, predicted and written by a worker (a top-level function of one picklable
argument); a log that fails is reported with its error and the others go on.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace

from ronin_cli.errors import RoninError
from ronin_cli.executors import SERIAL, Executor, run_all
from ronin_cli.predict import PredictConfig


@dataclass(frozen=True)
class PredictJob:
    log: str
    output: str
    config: PredictConfig
    fmt: str | None
    max_gap_s: float
    kind: str            # csv | tum


@dataclass(frozen=True)
class PredictOutcome:
    log: str
    output: str
    error: str | None = None
    summary: str = ""


def output_names(logs: list[str], out_dir: str, kind: str) -> list[str]:
    """One output path per log under ``out_dir``: the sequence's name (its folder for a
    ``data.hdf5`` / ``imuN.csv``), ``.csv`` or ``.tum``; two logs with one name are an error."""
    from ronin_cli.evaluate import sequence_name

    ext = ".tum" if kind == "tum" else ".csv"
    names = [os.path.splitext(sequence_name(p))[0] + ext for p in logs]
    seen: dict[str, str] = {}
    for log, name in zip(logs, names):
        if name in seen:
            raise RoninError(f"two inputs would both write {name} ({seen[name]} and {log})",
                             hint="Predict them into different folders")
        seen[name] = log
    return [os.path.join(out_dir, n) for n in names]


def run_job(job: PredictJob) -> PredictOutcome:
    from ronin_cli.core.metrics import path_length
    from ronin_cli.io import read_log
    from ronin_cli.io.writers import write_trajectory_csv, write_tum
    from ronin_cli.predict import predict

    try:
        traj = predict(read_log(job.log, job.fmt, max_gap_s=job.max_gap_s), job.config)
        if job.kind == "tum":
            write_tum(job.output, traj.time_s, traj.xy_m, traj.heading_rad)
        else:
            write_trajectory_csv(job.output, traj.time_s, traj.xy_m, traj.v_m_s, traj.heading_rad,
                                 sigma_v_m_s=traj.sigma_v_m_s, sigma_xy_m=traj.sigma_xy_m,
                             corr_v=traj.corr_v, corr_xy=traj.corr_xy)
        return PredictOutcome(job.log, job.output, None,
                              f"{traj.method}, {traj.time_s[-1] - traj.time_s[0]:.1f} s, "
                              f"{path_length(traj.xy_m):.1f} m")
    except RoninError as exc:
        return PredictOutcome(job.log, job.output, str(exc))
    except Exception as exc:  # noqa: BLE001 - one broken log must not end the batch
        first = str(exc).splitlines()[0][:160] if str(exc) else ""
        return PredictOutcome(job.log, job.output, f"{job.log}: unexpected {type(exc).__name__}: {first}")


def predict_many(logs: list[str], out_dir: str, config: PredictConfig, fmt: str | None = None,
                 max_gap_s: float = 1.0, kind: str = "csv", executor: Executor = SERIAL,
                 on_done: Callable[[PredictOutcome], None] | None = None) -> list[PredictOutcome]:
    """Predict every log into ``out_dir`` (created); outcomes in the order of ``logs``."""
    os.makedirs(out_dir, exist_ok=True)
    if (executor.jobs > 1 or executor.scheduler) and config.threads is None:
        config = replace(config, threads=1)
    jobs = [PredictJob(log, out, config, fmt, max_gap_s, kind)
            for log, out in zip(logs, output_names(logs, out_dir, kind))]
    return run_all(run_job, jobs, executor, None if on_done is None else (lambda _i, o: on_done(o)))
