"""Plots: a predicted trajectory, one sequence against its ground truth, and the paper's figure
of the ratio of sequences under ATE / RTE thresholds. Needs the ``plot`` extra (matplotlib)."""

from __future__ import annotations

import os

import numpy as np

from ronin_cli.errors import RoninError


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise RoninError("plotting needs matplotlib",
                         hint="pip install 'ronin-inertial[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(folder, f".ronin-{os.getpid()}-{os.path.basename(path)}")
    try:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format=os.path.splitext(path)[1][1:] or "png")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


ELLIPSE_EVERY_S = 10.0   # the plots' and the report page's 2-sigma ellipses: one every this many seconds


def _draw_ellipses(ax, xy_m: np.ndarray, sigma_xy_m: np.ndarray, at: np.ndarray, angle_deg: float = 0.0,
                   corr_xy: np.ndarray | None = None) -> None:
    """2-sigma ellipses of the (N, 2) sigmas (with their (N,) x-y correlations, None: along the
    axes) about the positions at indices ``at``, turned by ``angle_deg`` (as an alignment turned
    the track)."""
    from matplotlib.patches import Ellipse

    from ronin_cli.core.uncertainty import ellipse_axes

    major, minor, tilt = ellipse_axes(sigma_xy_m[at], None if corr_xy is None else corr_xy[at])
    for n, k in enumerate(at):
        ax.add_patch(Ellipse((float(xy_m[k, 0]), float(xy_m[k, 1])), 4.0 * float(major[n]),
                             4.0 * float(minor[n]), angle=angle_deg + float(np.degrees(tilt[n])),
                             facecolor="tab:red", alpha=0.15,
                             edgecolor="tab:red", lw=0.5,
                             label=f"2 sigma, every {ELLIPSE_EVERY_S:g} s" if n == 0 else None))


def _draw_plan(ax, floor_grid, xy_m: np.ndarray) -> None:
    """The floor plan's grid under the plot, framed on the (N, 2) positions with 10 m around."""
    from ronin_cli.floorplan_trajectory import plan_background

    image, extent = plan_background(floor_grid)
    ax.imshow(image, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=4, interpolation="nearest")
    lo, hi = xy_m.min(axis=0) - 10.0, xy_m.max(axis=0) + 10.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def plot_trajectory(path: str, xy_m: np.ndarray, title: str, gt_xy_m: np.ndarray | None = None,
                    floor_grid=None, time_s: np.ndarray | None = None, sigma_xy_m: np.ndarray | None = None,
                    corr_xy: np.ndarray | None = None) -> None:
    """Top view of a trajectory (and its ground truth), equal axes, metres; over the floor plan's
    ``io.floorplan.OccupancyGrid`` when given (rooms light, outside the floor dark); with the
    2-sigma ellipses of ``sigma_xy_m`` (N, 2) (tilted by their (N,) x-y correlations ``corr_xy``
    when given) every ``ELLIPSE_EVERY_S`` of ``time_s`` (N,) when given."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    if sigma_xy_m is not None and time_s is not None and time_s.shape[0] > 1:
        _draw_ellipses(ax, xy_m, sigma_xy_m, np.searchsorted(time_s, np.arange(time_s[0], time_s[-1], ELLIPSE_EVERY_S)),
                       corr_xy=corr_xy)
    if floor_grid is not None:
        _draw_plan(ax, floor_grid, xy_m if gt_xy_m is None else np.concatenate([xy_m, gt_xy_m]))
    if gt_xy_m is not None:
        ax.plot(gt_xy_m[:, 0], gt_xy_m[:, 1], color="0.3", lw=1.5, label="ground truth")
    ax.plot(xy_m[:, 0], xy_m[:, 1], color="tab:red", lw=1.2, label="predicted")
    ax.plot(xy_m[0, 0], xy_m[0, 1], "o", color="tab:green", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    _save(fig, path)
    plt.close(fig)


def plot_sequence(path: str, result, floor_grid=None) -> None:
    """Trajectory over ground truth, and position error over time, for a ``SequenceResult``; over
    the floor plan's ``io.floorplan.OccupancyGrid`` when given."""
    plt = _pyplot()
    m = result.metrics
    fig, (top, bottom) = plt.subplots(1, 2, figsize=(12, 5.5), gridspec_kw={"width_ratios": [1, 1.3]})
    track = result.aligned_track_m
    if floor_grid is not None:
        _draw_plan(top, floor_grid, np.concatenate([track, result.gt_xy_m]))
    sparse = result.track_xy_m is not None
    top.plot(result.gt_xy_m[:, 0], result.gt_xy_m[:, 1], color="0.3", lw=1.5, marker="o" if sparse else None,
             ms=4, label="ground truth" + (" (its fixes)" if sparse else ""))
    sigma = result.track_sigma_xy_m
    if sigma is not None and sigma.shape[0] == track.shape[0] and track.shape[0] > 1:
        every = max(1, int(ELLIPSE_EVERY_S * (track.shape[0] - 1) / max(result.metrics.duration_s, 1e-9)))
        _draw_ellipses(top, track, sigma, np.arange(every, track.shape[0], every), result.alignment.rotation_deg,
                       corr_xy=result.track_corr_xy)
    top.plot(track[:, 0], track[:, 1], color="tab:red", lw=1.2, label=result.method)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.grid(alpha=0.3)
    top.legend(fontsize=8)
    top.set_title(f"{result.sequence}\nATE {m.ate_m:.2f} m  RTE {m.rte_m:.2f} m  "
                  f"({m.length_m:.0f} m, {m.duration_s:.0f} s)", fontsize=9)
    t = result.time_s - result.time_s[0]
    err = np.linalg.norm(result.pred_xy_m - result.gt_xy_m, axis=1)
    bottom.plot(t, err, color="tab:red", lw=1)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("position error (m)")
    bottom.set_title(f"alignment: {result.alignment.describe()}", fontsize=9)
    bottom.grid(alpha=0.3)
    _save(fig, path)
    plt.close(fig)


def plot_threshold_ratio(path: str, results_by_method: dict[str, list]) -> None:
    """The paper's Fig. 5: ratio of sequences whose ATE / RTE is under each threshold."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, key, label in ((axes[0], "ate_m", "ATE"), (axes[1], "rte_m", "RTE")):
        top = max((max(getattr(r.metrics, key) for r in rs) for rs in results_by_method.values() if rs),
                  default=1.0)
        thresholds = np.linspace(0, min(top, 50.0) * 1.05, 200)
        for method, rs in results_by_method.items():
            values = np.array([getattr(r.metrics, key) for r in rs])
            ratio = (values[None, :] <= thresholds[:, None]).mean(axis=1)
            ax.plot(thresholds, ratio, lw=1.5, label=method)
        ax.set_xlabel(f"{label} threshold (m)")
        ax.set_ylabel("ratio of sequences")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    _save(fig, path)
    plt.close(fig)
