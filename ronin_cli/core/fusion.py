"""A trajectory fused with absolute position fixes: an extended Kalman filter and an RTS smoother.

The network's trajectory drifts without bound: its direction is the phone orientation's yaw plus
a learned offset (an arbitrary start and a slow drift), its speed a little short or long for a
walker it has not seen. Fixes (GPS, surveyed waypoints, a known point) are absolute but sparse and
noisy. The filter's state is the walker's position in the fixes' frame, the slowly varying turn
``theta`` from the trajectory's world to that frame and a speed scale ``s``:

    p_{k+1} = p_k + s_k R(theta_k) d_k        d_k: the trajectory's displacement over step k
    theta_{k+1} = theta_k + w_theta,  s_{k+1} = s_k + w_s        (random walks)

driven every ``step_s`` by the trajectory's displacement (its covariance from the model's learned
velocity covariance, errors correlated over a window, as ``core.uncertainty`` integrates them), and
corrected at each fix ``z = p + n`` (``n`` of the fix's own standard deviation; a fix more than
``gate`` sigmas away is rejected as an outlier). The forward pass is a filter (what a live stream
can know: ``StreamingFusion`` runs it as the rows come); the backward Rauch-Tung-Striebel pass
smooths a whole log with every fix. ``theta`` and
``s`` start from the rigid fit of the trajectory to its first fixes spanning ``init_travel_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import RoninError

# A phone's horizontal accuracy (Android, iOS) is the radius holding the fix with 68 % probability;
# for a 2-D Gaussian of standard deviation s per axis that radius is s * sqrt(-2 ln 0.32) = 1.51 s.
ACCURACY_TO_SIGMA = 1.0 / math.sqrt(-2.0 * math.log(0.32))


@dataclass(frozen=True)
class Fixes:
    """(M,) absolute times s (the trajectory's clock), (M, 2) positions m in the fixes' own frame
    and (M,) standard deviation per axis, m."""

    time_s: np.ndarray
    xy_m: np.ndarray
    sigma_m: np.ndarray
    source: str = "fixes"
    origin_latlon: tuple[float, float] | None = None   # GPS: where the east-north metres start


@dataclass(frozen=True)
class FusionConfig:
    step_s: float = 0.1                        # filter step; fixes are applied at the nearest step
    # theta's random walk: 1.8 deg of spread in 10 s. The least RMS error on 14 OxIOD training walks
    # with fixes every 30 s (benchmarks/fusion_outage.py; 1.1e-4, the spread of a game rotation
    # vector's drift alone, 15 deg in 10 minutes, let the filter grow overconfident and reject fixes)
    heading_walk_rad2_per_s: float = 1e-3
    scale_walk_per_s: float = 4e-5             # s's random walk: 0.05 of spread in a minute
    heading_sigma0_rad: float = math.radians(10.0)   # of the initial fit
    scale_sigma0: float = 0.2
    velocity_sigma_m_s: float = 0.15           # a trajectory without learned sigmas
    correlation_s: float = 2.0                 # the model's window: its errors' correlation time
    init_travel_m: float = 10.0                # fixes this far apart set the initial turn
    gate: float = 5.0                          # sigmas beyond which a fix is an outlier


@dataclass(frozen=True)
class FusedTrajectory:
    """(N,) times, (N, 2) fused positions and velocities in the fixes' frame, (N, 2) position
    standard deviations, (N,) the turn theta (rad) and speed scale; how many fixes were used and
    rejected."""

    time_s: np.ndarray
    xy_m: np.ndarray
    v_m_s: np.ndarray
    sigma_xy_m: np.ndarray
    heading_offset_rad: np.ndarray
    speed_scale: np.ndarray
    used: int
    rejected: int


def fuse(time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray, fixes: Fixes,
         sigma_v_m_s: np.ndarray | None = None, config: FusionConfig = FusionConfig(),
         smooth: bool = True) -> FusedTrajectory:
    """The (N,) / (N, 2) trajectory (its own world) fused with ``fixes``: the filter alone
    (``smooth=False``), or filter and smoother."""
    inside = (fixes.time_s >= time_s[0]) & (fixes.time_s <= time_s[-1])
    if inside.sum() < 1:
        raise RoninError(f"no fix falls within the trajectory's time ({time_s[0]:.3f}-{time_s[-1]:.3f} s; the fixes "
                         f"span {fixes.time_s.min():.3f}-{fixes.time_s.max():.3f} s)", path=fixes.source,
                         hint="Give the fixes' times on the log's own clock")
    f_t, f_xy, f_sigma = fixes.time_s[inside], fixes.xy_m[inside], fixes.sigma_m[inside]
    grid = np.arange(time_s[0], time_s[-1] + 0.5 * config.step_s, config.step_s)
    grid[-1] = min(grid[-1], time_s[-1])
    at = np.stack([np.interp(grid, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    d = np.diff(at, axis=0)                                      # (K-1, 2) displacement per step
    var_v = (np.full((time_s.shape[0], 2), config.velocity_sigma_m_s ** 2) if sigma_v_m_s is None
             else sigma_v_m_s ** 2)
    var_at = np.stack([np.interp(grid, time_s, var_v[:, c]) for c in range(2)], axis=1)
    dt = np.diff(grid)
    disp_var = 0.5 * (var_at[1:] + var_at[:-1]) * (config.correlation_s * dt)[:, None]
    theta0, p0 = _initial_turn(time_s, xy_m, f_t, f_xy, config)
    step_of = np.clip(np.round((f_t - grid[0]) / config.step_s).astype(int), 0, grid.shape[0] - 1)
    x = np.array([p0[0], p0[1], theta0, 1.0])
    # before the first fix the start is only as good as the fit: its sigma, and the turn's
    P = np.diag([f_sigma[0] ** 2 + 1.0, f_sigma[0] ** 2 + 1.0, config.heading_sigma0_rad ** 2,
                 config.scale_sigma0 ** 2])
    n = grid.shape[0]
    xs_f, Ps_f = np.empty((n, 4)), np.empty((n, 4, 4))
    xs_p, Ps_p, Fs = np.empty((n, 4)), np.empty((n, 4, 4)), np.empty((n, 4, 4))
    fixes_at: dict[int, list[int]] = {}
    for i, k in enumerate(step_of):
        fixes_at.setdefault(int(k), []).append(i)
    used = rejected = 0
    for k in range(n):
        if k > 0:
            x, P, Fs[k] = _predict(x, P, d[k - 1], disp_var[k - 1], float(dt[k - 1]), config)
        else:
            Fs[k] = np.eye(4)
        xs_p[k], Ps_p[k] = x, P
        for i in fixes_at.get(k, []):
            x, P, ok = _correct(x, P, f_xy[i], float(f_sigma[i]), config.gate)
            used, rejected = used + ok, rejected + (not ok)
        xs_f[k], Ps_f[k] = x, P
    xs, Ps = xs_f, Ps_f
    if smooth:
        xs, Ps = xs_f.copy(), Ps_f.copy()
        for k in range(n - 2, -1, -1):
            C = Ps_f[k] @ Fs[k + 1].T @ np.linalg.inv(Ps_p[k + 1])
            xs[k] = xs_f[k] + C @ (xs[k + 1] - xs_p[k + 1])
            Ps[k] = Ps_f[k] + C @ (Ps[k + 1] - Ps_p[k + 1]) @ C.T
    return _on_frames(time_s, xy_m, v_m_s, grid, at, xs, Ps, used, rejected)


def _predict(x: np.ndarray, P: np.ndarray, dk: np.ndarray, disp_var: np.ndarray, dt: float,
             config: FusionConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One step: the state (4,) and covariance (4, 4) moved by the trajectory's displacement ``dk``
    (2,) of variance ``disp_var`` (2,) over ``dt`` s; returns them and the step's Jacobian."""
    c, s = math.cos(x[2]), math.sin(x[2])
    r = np.array([[c, -s], [s, c]])
    rd = r @ dk
    F = np.eye(4)
    F[0:2, 2] = x[3] * np.array([-s * dk[0] - c * dk[1], c * dk[0] - s * dk[1]])
    F[0:2, 3] = rd
    x = x.copy()
    x[0:2] += x[3] * rd
    Q = np.zeros((4, 4))
    Q[0:2, 0:2] = x[3] ** 2 * (r * disp_var) @ r.T
    Q[2, 2] = config.heading_walk_rad2_per_s * dt
    Q[3, 3] = config.scale_walk_per_s * dt
    return x, F @ P @ F.T + Q, F


_EYE2 = np.eye(2)
_H = np.eye(2, 4)


def _correct(x: np.ndarray, P: np.ndarray, z: np.ndarray, sigma: float, gate: float
             ) -> tuple[np.ndarray, np.ndarray, bool]:
    """The state and covariance corrected by the fix ``z`` (2,) of ``sigma`` per axis, or left as
    they are (False) when it lies more than ``gate`` sigmas away."""
    innovation = z - x[0:2]
    S = P[0:2, 0:2] + sigma ** 2 * _EYE2
    if float(innovation @ np.linalg.solve(S, innovation)) > gate ** 2:
        return x, P, False
    K = P[:, 0:2] @ np.linalg.inv(S)
    x = x + K @ innovation
    P = (np.eye(4) - K[:, 0:2] @ _H) @ P
    return x, 0.5 * (P + P.T), True


def _initial_turn(time_s, xy_m, f_t, f_xy, config: FusionConfig) -> tuple[float, np.ndarray]:
    """theta0 and the start position (fixes' frame) from the rigid fit of the trajectory to its
    first fixes spanning ``init_travel_m`` (all of them when none do)."""
    from ronin_cli.core.align import fit_rigid_2d

    at = np.stack([np.interp(f_t, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    travel = np.linalg.norm(f_xy - f_xy[0], axis=1)
    far = np.nonzero(travel >= config.init_travel_m)[0]
    last = int(far[0]) if far.size else f_t.shape[0] - 1
    if last == 0:   # one fix: it places the start; the turn is unknown (0)
        return 0.0, f_xy[0] - (at[0] - xy_m[0])
    rot, shift = fit_rigid_2d(at[:last + 1], f_xy[:last + 1])
    theta = math.atan2(rot[1, 0], rot[0, 0])
    return theta, rot @ xy_m[0] + shift


def _on_frames(time_s, xy_m, v_m_s, grid, at, xs, Ps, used, rejected) -> FusedTrajectory:
    """The filter's states carried onto every frame: from the step at or before it, the
    trajectory's own displacement since, turned and scaled."""
    j = np.clip(np.searchsorted(grid, time_s, side="right") - 1, 0, grid.shape[0] - 1)
    theta, scale = xs[j, 2], xs[j, 3]
    c, s = np.cos(theta), np.sin(theta)
    rel = xy_m - at[j]
    xy = xs[j, 0:2] + scale[:, None] * np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)
    v = scale[:, None] * np.stack([c * v_m_s[:, 0] - s * v_m_s[:, 1], s * v_m_s[:, 0] + c * v_m_s[:, 1]], 1)
    sigma = np.sqrt(np.stack([Ps[j, 0, 0], Ps[j, 1, 1]], axis=1))
    return FusedTrajectory(time_s, xy, v, sigma, theta, scale, used, rejected)


class StreamingFusion:
    """The forward filter of ``fuse(..., smooth=False)`` run as the trajectory arrives (``ronin
    stream --fuse``): ``push`` takes the next frames, ``finish`` ends the stream, and each returns
    the frames now final in the fixes' frame, as the whole-log filter places them.

    The fixes are known from the start (a file on the stream's clock). The initial turn needs the
    trajectory up to the first fix ``init_travel_m`` (10 m) from the first, so frames are held until
    the stream reaches it, or until ``max_wait_s`` after the first fix, when the fixes so far set it
    (then the rows differ from the whole-log filter's, which would have waited for that fix); after
    that a frame waits at most one filter step (0.1 s). The newest frame is always held: at the
    stream's end it may fall to a last, shorter step."""

    def __init__(self, fixes: Fixes, config: FusionConfig = FusionConfig(), max_wait_s: float = 120.0):
        self.max_wait_s = max_wait_s             # after the first fix, the longest rows wait for the start
        order = np.argsort(fixes.time_s, kind="stable")
        self.fixes = Fixes(fixes.time_s[order], fixes.xy_m[order], fixes.sigma_m[order], fixes.source)
        self.config = config
        self.used = self.rejected = 0
        self._t0: float | None = None
        self._delta = 0.0                        # np.arange's own step between grid values
        self._x: np.ndarray | None = None        # the state and covariance after step self._k
        self._P: np.ndarray | None = None
        self._k = 0
        self._at_k = np.zeros(2)                 # the trajectory at step k's time, and its velocity variance
        self._var_k = np.zeros(2)
        self._next_fix = 0
        self._fix_step = np.zeros(0, dtype=np.int64)
        # frames not yet written (before the start: every frame), and how many leading ones were
        # written already (kept as the interpolation's left end)
        self._t = np.empty(0)
        self._xy = np.empty((0, 2))
        self._v = np.empty((0, 2))
        self._var = np.empty((0, 2))
        self._flags = np.empty(0, dtype=bool)
        self._written = 0

    @property
    def started(self) -> bool:
        return self._x is not None

    def push(self, time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray, window_last: np.ndarray,
             sigma_v_m_s: np.ndarray | None = None):
        """Add the next (K,) frames: times, (K, 2) positions and velocities in the trajectory's
        world, (K,) row flags, (K, 2) velocity sigmas or None. Returns (times, positions,
        velocities, flags, velocity sigmas, position sigmas) of the frames now final, in the fixes'
        frame (the velocity sigmas as given, or the filter's one ``velocity_sigma_m_s``)."""
        if time_s.shape[0] == 0:
            return _no_rows()
        var = (np.full(v_m_s.shape, self.config.velocity_sigma_m_s ** 2) if sigma_v_m_s is None
               else sigma_v_m_s ** 2)
        if self._t0 is None:
            self._t0 = float(time_s[0])
            self._delta = (self._t0 + self.config.step_s) - self._t0
        self._t = np.concatenate([self._t, time_s])
        self._xy = np.concatenate([self._xy, xy_m])
        self._v = np.concatenate([self._v, v_m_s])
        self._var = np.concatenate([self._var, var])
        self._flags = np.concatenate([self._flags, window_last])
        if not self.started and not self._start(final=False):
            return _no_rows()
        return self._advance(final=False)

    def finish(self):
        """The stream ended: the frames still held, after the last (possibly shorter) step."""
        if self._t0 is None:
            return _no_rows()
        if not self.started and not self._start(final=True):
            raise RoninError(f"no fix falls within the stream's time ({self._t0:.3f}-{self._t[-1]:.3f} s)",
                             path=self.fixes.source, hint="Give the fixes' times on the stream's own clock")
        return self._advance(final=True)

    def _start(self, final: bool) -> bool:
        """Start the filter once the stream has reached the fix that sets the initial turn."""
        assert self._t0 is not None
        latest = float(self._t[-1])
        f = self.fixes
        inside = (f.time_s >= self._t0) & ((f.time_s <= latest) if final else True)
        if not inside.any():
            return False
        first = int(np.argmax(inside))
        f_t, f_xy = f.time_s[inside], f.xy_m[inside]
        far = np.nonzero(np.linalg.norm(f_xy - f_xy[0], axis=1) >= self.config.init_travel_m)[0]
        if not final and latest - f_t[0] >= self.max_wait_s and (far.size == 0 or f_t[far[0]] > latest):
            # the fixes so far never span the distance: start from them rather than hold every row
            keep = f_t <= latest
            f_t, f_xy = f_t[keep], f_xy[keep]
            far = np.nonzero(np.linalg.norm(f_xy - f_xy[0], axis=1) >= self.config.init_travel_m)[0]
            final = True
        if far.size == 0 and not final:
            return False
        last = int(far[0]) if far.size else f_t.shape[0] - 1
        if f_t[last] > latest:
            return False
        theta0, p0 = _initial_turn(self._t, self._xy, f_t, f_xy, self.config)
        sigma0 = float(f.sigma_m[first])
        self._x = np.array([p0[0], p0[1], theta0, 1.0])
        self._P = np.diag([sigma0 ** 2 + 1.0, sigma0 ** 2 + 1.0, self.config.heading_sigma0_rad ** 2,
                           self.config.scale_sigma0 ** 2])
        self._next_fix = first
        self._fix_step = np.round((f.time_s - self._t0) / self.config.step_s).astype(np.int64)   # nearest step
        self._at_k = self._interp(self._t0, self._xy)
        self._var_k = self._interp(self._t0, self._var)
        self._apply_fixes(0, None)
        return True

    def _interp(self, at: float, values: np.ndarray) -> np.ndarray:
        return np.array([np.interp(at, self._t, values[:, 0]), np.interp(at, self._t, values[:, 1])])

    def _apply_fixes(self, k: int, until_s: float | None) -> None:
        """Correct by the fixes that fall to step ``k`` (the nearest step), or with ``until_s``
        every fix left up to that time (the stream's last step)."""
        assert self._t0 is not None and self._x is not None and self._P is not None
        f = self.fixes
        while self._next_fix < f.time_s.shape[0]:
            ft = float(f.time_s[self._next_fix])
            if until_s is not None and ft > until_s:
                break
            if until_s is None and self._fix_step[self._next_fix] > k:
                break
            self._x, self._P, ok = _correct(self._x, self._P, f.xy_m[self._next_fix],
                                            float(f.sigma_m[self._next_fix]), self.config.gate)
            self.used, self.rejected = self.used + ok, self.rejected + (not ok)
            self._next_fix += 1

    def _advance(self, final: bool):
        """Take every step the frames allow; return the frames they make final."""
        assert self._t0 is not None and self._x is not None and self._P is not None
        cfg, t0 = self.config, self._t0
        latest = float(self._t[-1])
        # np.arange(t0, latest + step / 2, step) has this many values (the whole-log filter's grid)
        total = int(math.ceil(((latest + 0.5 * cfg.step_s) - t0) / cfg.step_s)) if final else None
        grid = [t0 + self._k * self._delta]
        states = [(self._x, self._P, self._at_k)]
        steps: list[float] = []          # the step times these frames allow
        while True:
            nxt = t0 + (self._k + 1 + len(steps)) * self._delta
            if total is None:
                if nxt > latest:
                    break
            elif self._k + 1 + len(steps) >= total:
                break
            steps.append(min(nxt, latest))
        if steps:   # the trajectory and its variance at every step time: one interpolation each
            times = np.asarray(steps)
            at_all = np.stack([np.interp(times, self._t, self._xy[:, 0]), np.interp(times, self._t, self._xy[:, 1])], 1)
            var_all = np.stack([np.interp(times, self._t, self._var[:, 0]),
                                np.interp(times, self._t, self._var[:, 1])], 1)
        for n, nxt in enumerate(steps):
            at, var = at_all[n], var_all[n]
            dt = nxt - grid[-1]
            disp_var = 0.5 * (var + self._var_k) * (cfg.correlation_s * dt)
            self._x, self._P, _ = _predict(self._x, self._P, at - self._at_k, disp_var, dt, cfg)
            self._k += 1
            self._at_k, self._var_k = at, var
            last_step = total is not None and self._k + 1 >= total
            self._apply_fixes(self._k, latest if last_step else None)
            grid.append(nxt)
            states.append((self._x, self._P, at))
        if final:   # the fixes past the last step's time, up to the stream's end, fall to it
            self._apply_fixes(self._k, latest)
            states[-1] = (self._x, self._P, states[-1][2])
        end = self._t.shape[0] if final else self._t.shape[0] - 1
        begin = self._written
        if end <= begin:
            return _no_rows()
        t = self._t[begin:end]
        j = np.clip(np.searchsorted(np.asarray(grid), t, side="right") - 1, 0, len(grid) - 1)
        xs = np.array([state[0] for state in states])[j]
        at_j = np.array([state[2] for state in states])[j]
        sigma = np.sqrt(np.array([[state[1][0, 0], state[1][1, 1]] for state in states]))[j]
        theta, scale = xs[:, 2], xs[:, 3]
        c, s = np.cos(theta), np.sin(theta)
        rel = self._xy[begin:end] - at_j
        xy = xs[:, 0:2] + scale[:, None] * np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)
        vv = self._v[begin:end]
        v = scale[:, None] * np.stack([c * vv[:, 0] - s * vv[:, 1], s * vv[:, 0] + c * vv[:, 1]], 1)
        flags = self._flags[begin:end]
        sigma_v = np.sqrt(self._var[begin:end])
        keep = max(end - 1, 0)      # the last frame written stays as the interpolation's left end
        self._t, self._xy, self._v = self._t[keep:], self._xy[keep:], self._v[keep:]
        self._var, self._flags = self._var[keep:], self._flags[keep:]
        self._written = end - keep
        return t, xy, v, flags, sigma_v, sigma


def _no_rows():
    return (np.empty(0), np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=bool), np.empty((0, 2)),
            np.empty((0, 2)))
