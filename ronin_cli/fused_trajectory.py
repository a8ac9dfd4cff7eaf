"""A predicted trajectory corrected with absolute fixes (``ronin predict --fuse``): the fixes read
(``io.fixes``), fused by filter and smoother (``core.fusion``), the trajectory rewritten in their frame."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ronin_cli.core.fusion import FusionConfig, fuse
from ronin_cli.io.fixes import read_all_fixes
from ronin_cli.predict import Trajectory


def fuse_trajectory(traj: Trajectory, sources: tuple[str, ...] | list[str], log_path: str,
                    config: FusionConfig | None = None) -> tuple[Trajectory, tuple[float, float] | None]:
    """``traj`` corrected with the fixes of ``sources`` (``gps`` or files, all in one frame; see
    ``io.fixes.read_fixes``), in that frame, with the filter's position sigmas; and where its metres
    start on the Earth when every source is GPS, else None."""
    fixes = read_all_fixes(sources, log_path)
    base = config or FusionConfig()
    config = replace(base, correlation_s=traj.window_s or base.correlation_s)
    network_sigma = traj.network_sigma_v_m_s
    fused = fuse(traj.time_s, traj.xy_m, traj.v_m_s, fixes, network_sigma, config)
    note = (f"fused with {fused.used} fixes ({fixes.source}; {fused.rejected} rejected as outliers) by a filter "
            f"and smoother: positions in the fixes' frame; speed scale {np.median(fused.speed_scale):.2f} (median)")
    # without a learned covariance the filter assumed one velocity sigma: that is what is written
    sigma_v = (network_sigma if network_sigma is not None
               else np.full_like(traj.v_m_s, config.velocity_sigma_m_s))
    return replace(traj, xy_m=fused.xy_m, v_m_s=fused.v_m_s, sigma_v_m_s=sigma_v, sigma_v_net_m_s=sigma_v,
                   sigma_xy_m=fused.sigma_xy_m, corr_v=None, corr_xy=None, corr_v_net=None,
                   notes=traj.notes + (note,)), fixes.origin_latlon
