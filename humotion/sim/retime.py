"""Retiming a plan along its own path: time-optimal path parameterisation with :mod:`toppra`.

The path stays, only the timing changes. The plan's T frames are the path; its parameter
``s`` is the plan's own time (seconds), so the path speed ``sd = ds/dt`` is 1 on the original
timing and 0.5 where the retimed plan runs twice as slow. Between frames the path is a cubic
spline (:class:`toppra.SplineInterpolator`) through the frames in tangent coordinates (the
steps of :func:`mujoco.mj_differentiatePos` added up, nv wide), mapped back to qpos with
:func:`mujoco.mj_integratePos` from the frame before, so the free joint's quaternion stays
a unit quaternion and the base's path is part of the path.

TOPP-RA finds the fastest ``s(t)`` whose path speed never exceeds a cap (1 by default: a plan
is never sped up, only slowed where the limits force it), at gridpoints two per frame
interval, under these limits per joint (all linear in ``u = sdd`` and ``x = sd^2``):

- speed ``|q' sd| <= velocity``,
- acceleration ``|q' u + q'' x| <= acceleration``,
- torque: ``tau = a u + b x + c`` from MuJoCo inverse dynamics
  (:func:`humotion.sim.dynamics.inverse_torques`: the floating base carried by the feet) at
  ``(q, 0, q')``, ``(q, q', q'')`` and ``(q, 0, 0)``, without the joints' damping, plus the
  servo's torque-speed line,
- and, with ``zmp_margin``, balance: the zero-moment point ``zmp_margin`` inside the support
  polygon wherever the CoM is (:mod:`humotion.sim.zmp_rows`: the ZMP is linear in ``u`` and
  ``x`` too). A quick lean or arm swing whose CoM stays over the feet but whose ZMP leaves them
  is slowed there, and the report names "ZMP" as what binds.

The torque-speed line. A servo gives its stall torque ``S`` at rest and nothing at its no-load
speed: ``|tau| <= S - D |qd|`` (the XM430-W350 of humo20 and the OP3: 4.1 N m, 0 at 4.8 rad/s,
D = 0.85 N m s/rad; humo20.xml models the line as that joint damping, which the check's
inverse dynamics charges). ``D |qd| = D |q'| sqrt(x)`` is not linear in ``x``, so it is replaced
by its tangent at a speed ``v0``: ``D |qd| <= D (qd^2 + v0^2) / (2 v0)``, linear in ``x``,
exact at ``qd = v0`` and above the line elsewhere: a conservative straight line inside the
servo's curve, not a box. ``v0`` starts at the plan's own speed (at most the speed limit) and is
then set to the speeds of the solution and solved again; each re-solve keeps the last solution
feasible, so it can only be as fast or faster. A robot without such a line (the G1: no joint
damping) keeps its plain velocity and force limits.

The result is measured the way :mod:`humotion.sim.check` measures a plan (finite-difference
speeds and accelerations, :func:`humotion.sim.dynamics.analyse_feasibility` torques); torque and
acceleration limits are used at ``safety`` (0.95) of their value and the speed limit at 0.99,
and where the measured result still exceeds a limit the limits around those frames are
tightened and the path retimed again. A plan already within its limits (and not capped) is
returned as it is: stretch exactly 1.0, the same frames.

Shapes: T frames, nq / nv the model's sizes, J joints (the SimRobot's), N+1 gridpoints.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, replace

import mujoco
import numpy as np
import toppra
from toppra.constraint import DiscretizationType, LinearConstraint
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

from humotion.errors import ConfigError, InputError
from humotion.sim.derivatives import accelerations, velocities
from humotion.sim.dynamics import analyse_feasibility, inverse_torques
from humotion.sim.balance import analyse_balance
from humotion.sim.scene import SimRobot
from humotion.sim.settings import Settings, default_settings
from humotion.sim.zmp_rows import path_balance

GRID_PER_FRAME = 2     # TOPP-RA gridpoints per frame interval (1 gives ~4 % longer plans)
SPEED_SAFETY = 0.99    # finite-difference speeds are chords of the continuous ones: little margin needed
TIGHTEN = 0.85         # limits near frames still over after a round are tightened by this
_SLOW = 1e-6           # a path speed this far below 1 (or its cap) counts as slowed
_SD_MIN = 1e-4         # floor on the path speed (a stop on the path costs 1e4 x its length, not inf)
_OVER = 1e-3           # a ratio this far above 1 is over (the check's tolerance)


@dataclass(frozen=True)
class Limits:
    """Per-joint limits a retimed plan must respect, (J,) each in SimRobot joint order; inf: none.

    Attributes:
        velocity: rad/s.
        acceleration: rad/s^2.
        torque: N m at rest (the servo's stall torque / the actuator's force limit).
        torque_speed: N m s/rad, slope of the torque-speed line: at speed w the servo has
            ``torque - torque_speed * |w|`` left (0 where the servo has no such line).
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray
    torque_speed: np.ndarray

    @classmethod
    def of_check(cls, sim: SimRobot, settings: Settings | None = None) -> "Limits":
        """The limits :func:`humotion.sim.check.check` applies: servo speed and force limits
        times ``speed_ratio_max`` / ``torque_ratio_max``, the MJCF's joint damping as the
        torque-speed line, no acceleration limit."""
        s = settings or default_settings()
        return cls(velocity=np.asarray(sim.velocity_limits, float) * s.speed_ratio_max,
                   acceleration=np.full(len(sim.joint_names), np.inf),
                   torque=np.asarray(sim.force_limits, float) * s.torque_ratio_max,
                   torque_speed=sim.model.dof_damping[sim.dof_adr].astype(float))

    @classmethod
    def of_robot(cls, sim: SimRobot, robot, playback: bool = True, settings: Settings | None = None) -> "Limits":
        """The check's limits, with the robot config's speed limits on top
        (``robot.velocity_limits(playback)``) and, for playback, its acceleration limits
        (``robot.acceleration_limits()``); ``robot`` is a :class:`humotion.retarget.robots.Robot`."""
        base = cls.of_check(sim, settings)
        vel = np.minimum(base.velocity, _by_joint(sim, robot.velocity_limits(playback=playback)))
        acc = _by_joint(sim, robot.acceleration_limits()) if playback else base.acceleration
        return replace(base, velocity=vel, acceleration=acc)


def _by_joint(sim: SimRobot, limits: dict) -> np.ndarray:
    """(J,) values of a {joint name: value} mapping, inf for joints it leaves out."""
    return np.array([float(limits.get(n, np.inf)) for n in sim.joint_names])


@dataclass
class Retimed:
    """Outcome of :func:`retime`.

    Attributes:
        qpos: (T', nq) the plan on its new timing, at the same fps (the input itself when unchanged).
        fps: frames per second.
        stretch: new duration / old (T' / T; 1.0 exactly when unchanged).
        segments: where the plan was slowed, on the original time line: a list of
            {"from_s", "to_s", "factor" (new duration / old of that stretch), "limit" (what binds:
            "torque r_el", "speed l_sho_pitch", "acceleration ...", "cap")}.
        source_time_s: (T',) time in the original plan of each output frame.
        within_limits: True when the measured result respects every limit.
        frames_over: how many frames of the result are over a limit (0 when within them).
        peak: measured peak ratio to its limit of "speed", "acceleration", "torque" (result).
        peak_before: the same for the input plan.
        frames_before: T, the input's frame count.
        rounds: TOPP-RA solves run (0 when nothing needed changing).
        note: why the plan could not be retimed, when it could not ("" otherwise).
        zmp_frames_over: frames whose ZMP is outside the check's tolerance (with the CoM
            inside) when retimed with ``zmp_margin``; 0 otherwise.
    """

    qpos: np.ndarray
    fps: float
    stretch: float
    segments: list[dict]
    source_time_s: np.ndarray
    within_limits: bool
    frames_over: int
    peak: dict
    peak_before: dict
    frames_before: int
    rounds: int = 0
    note: str = ""
    zmp_frames_over: int = 0

    @property
    def changed(self) -> bool:
        return self.rounds > 0 and self.stretch != 1.0

    def info(self) -> dict:
        """The figures for a report (JSON-ready, without the per-frame arrays)."""
        return {"stretch": float(self.stretch), "duration_before_s": self.frames_before / self.fps,
                "duration_after_s": len(self.qpos) / self.fps, "segments": [dict(s) for s in self.segments],
                "within_limits": bool(self.within_limits), "frames_over": self.frames_over,
                "peak_ratios": dict(self.peak), "peak_ratios_before": dict(self.peak_before),
                "rounds": self.rounds, "note": self.note, "zmp_frames_over": self.zmp_frames_over}


# -- the path ------------------------------------------------------------------------------

class _Path:
    """The frames (T, nq) as a path over s in [0, (T-1)/fps]: a cubic spline in tangent
    coordinates (T, nv) through the frames, back to qpos from the frame before."""

    def __init__(self, model: mujoco.MjModel, qpos: np.ndarray, fps: float):
        self.model, self.qpos, self.fps = model, qpos, fps
        T = len(qpos)
        steps = np.zeros((T - 1, model.nv))
        for t in range(T - 1):
            mujoco.mj_differentiatePos(model, steps[t], 1.0, qpos[t], qpos[t + 1])
        self.coords = np.vstack([np.zeros(model.nv), np.cumsum(steps, axis=0)])
        self.knots = np.arange(T) / fps
        self.spline = toppra.SplineInterpolator(self.knots, self.coords)

    @property
    def end(self) -> float:
        return float(self.knots[-1])

    def qpos_at(self, s: np.ndarray) -> np.ndarray:
        """(n, nq) configurations at path times ``s`` (n,); a frame's own qpos at its knot."""
        s = np.asarray(s, float)
        k = s * self.fps
        T = len(self.qpos)
        out = np.empty((len(s), self.model.nq))
        c = self.spline(s)
        for n, (kn, cn) in enumerate(zip(k, c)):
            r = int(round(kn))
            if abs(kn - r) < 1e-6 and 0 <= r < T:
                out[n] = self.qpos[r]
                continue
            i = int(np.clip(np.floor(kn), 0, T - 2))
            q = self.qpos[i].copy()
            mujoco.mj_integratePos(self.model, q, cn - self.coords[i], 1.0)
            out[n] = q
        return out


@dataclass
class _Dynamics:
    """Everything the constraints need at the N+1 gridpoints, computed once per plan.

    ps, pss: (N+1, J) the joints' path derivatives q', q''; tau_a, tau_b, tau_c: (N+1, J)
    rigid-body joint torques (no damping) as ``tau = tau_a u + tau_b x + tau_c``."""

    ps: np.ndarray
    pss: np.ndarray
    tau_a: np.ndarray
    tau_b: np.ndarray
    tau_c: np.ndarray


def _undamped(sim: SimRobot) -> SimRobot:
    """``sim`` with the joints' damping off: inverse dynamics gives the rigid-body torque, the
    damping (the torque-speed line) is bounded apart, linearly in sd^2."""
    model = copy.copy(sim.model)
    model.dof_damping[:] = 0.0
    return replace(sim, model=model)


def _path_dynamics(sim: SimRobot, q: np.ndarray, ps: np.ndarray, pss: np.ndarray, settings: Settings) -> _Dynamics:
    """The path's dynamics from its configurations ``q`` (N+1, nq) and derivatives ``ps``,
    ``pss`` (N+1, nv) at the gridpoints."""
    rigid = _undamped(sim)
    zero = np.zeros_like(ps)
    h = settings.contact_height_m
    tau_c = inverse_torques(rigid, q, zero, zero, h)
    tau_a = inverse_torques(rigid, q, zero, ps, h) - tau_c
    tau_b = inverse_torques(rigid, q, ps, pss, h) - tau_c
    return _Dynamics(ps[:, sim.dof_adr], pss[:, sim.dof_adr], tau_a, tau_b, tau_c)


# -- the constraint ------------------------------------------------------------------------

class _ServoConstraint(LinearConstraint):
    """Speed, acceleration and torque (with the torque-speed tangent) of every joint, and the
    path-speed cap, as one canonical linear constraint ``F (a u + b x + c) <= g`` (each row
    divided by its limit, so ``g`` is 1) with ``xbound``; interpolation discretisation.

    Args:
        dyn: the path's dynamics at the gridpoints.
        names: (J,) joint names, for the labels.
        limits: the limits.
        scale: (N+1,) factor on every limit at each gridpoint (the local tightening, <= 1).
        v0: (N+1, J) tangent speed of the torque-speed bound, rad/s (> 0).
        cap: (N+1,) largest path speed.
        safety: factor on the torque and acceleration limits.
        zmp: (a, b, c) (N+1, K) rows ``a u + b x + c <= 1`` keeping the ZMP over the feet
            (:meth:`humotion.sim.zmp_rows.PathBalance.rows`), or None.
    """

    def __init__(self, dyn: _Dynamics, names, limits: Limits, scale: np.ndarray, v0: np.ndarray,
                 cap: np.ndarray, safety: float, zmp: tuple | None = None):
        super().__init__()
        self.set_discretization_type(DiscretizationType.Interpolation)
        self.identical = True
        self.dof = dyn.ps.shape[1]
        self._format_string = "    humotion servo limits\n"
        names = np.asarray(names, object)
        a, b, c, self.labels = [], [], [], []
        acc = np.isfinite(limits.acceleration)
        if acc.any():
            lim = limits.acceleration[acc] * safety * scale[:, None]
            a.append(dyn.ps[:, acc] / lim)
            b.append(dyn.pss[:, acc] / lim)
            c.append(np.zeros_like(lim))
            self.labels += [f"acceleration {n}" for n in names[acc]]
        tq = np.isfinite(limits.torque)
        if tq.any():
            lim = limits.torque[tq] * safety * scale[:, None]
            D, w = limits.torque_speed[tq], v0[:, tq]
            kx, k0 = D * dyn.ps[:, tq] ** 2 / (2 * w), D * w / 2
            # Where even standing still on the path is over (a static load: a hop, a pose the
            # servo cannot hold), timing cannot help: no torque row there, no time spent on it;
            # the measured result says it is over.
            self.static = np.abs(dyn.tau_c[:, tq]) + k0 > lim
            keep = ~self.static
            for sign in (1.0, -1.0):
                a.append(keep * sign * dyn.tau_a[:, tq] / lim)
                b.append(keep * (sign * dyn.tau_b[:, tq] + kx) / lim)
                c.append(keep * (sign * dyn.tau_c[:, tq] + k0) / lim)
                self.labels += [f"torque {n}" for n in names[tq]]
            self.static_joints = names[tq]
        else:
            self.static, self.static_joints = np.zeros((len(cap), 0), bool), names[:0]
        self._zmp_columns = 0
        if zmp is not None and zmp[0].shape[1]:
            for part, rows in zip((a, b, c), zmp):
                part.append(rows)
            self._zmp_columns = zmp[0].shape[1]
            self.labels += ["ZMP"] * self._zmp_columns
        if a:
            self.a, self.b, self.c = (np.hstack(v) for v in (a, b, c))
            m, n_acc = self.a.shape[1], int(acc.sum())
            # Acceleration rows are two-sided (|v| <= 1); the torque rows are +/- pairs already.
            self.F = np.vstack([np.eye(m), -np.eye(m)[:n_acc]])
            self.g = np.ones(len(self.F))
        else:
            self.a = self.b = self.c = self.F = self.g = None
        self._speed = np.abs(dyn.ps) / (limits.velocity * SPEED_SAFETY * scale[:, None])  # per unit sd
        self._speed_labels = [f"speed {n}" for n in names]
        with np.errstate(divide="ignore"):
            x_speed = 1.0 / np.max(self._speed, axis=1, initial=0.0) ** 2
        self._cap = cap
        self.xbound = np.stack([np.zeros(len(cap)), np.minimum(x_speed, cap ** 2)], axis=1)

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        a, b, c, F, g, xbound, ubound = canlinear_colloc_to_interpolate(
            self.a, self.b, self.c, self.F, self.g, self.xbound.copy(), None, gridpoints, identical=True)
        return a, b, c, F, g, ubound, xbound  # toppra's order here differs from the helper's

    def closeness(self, u: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(N+1, rows) each limit's use at the solution (u (N+1,), x (N+1,); 1: at the limit),
        and the rows' labels."""
        cols = []
        if self.a is not None:
            v = self.a * u[:, None] + self.b * x[:, None] + self.c
            k = v.shape[1] - self._zmp_columns
            cols = [np.abs(v[:, :k]), v[:, k:]]  # the ZMP rows are one-sided
        cols += [self._speed * np.sqrt(x)[:, None], (np.sqrt(x) / self._cap)[:, None]]
        return np.hstack(cols), self.labels + self._speed_labels + ["cap"]


def _solve(path: _Path, grid: np.ndarray, constraint: _ServoConstraint, sd_start: float, sd_end: float):
    """(sd (N+1,), sdd (N,)) of the fastest parameterisation, or None. The end speed falls back
    to half, then to rest, where the asked one cannot be reached; the start speed is the
    asked one clipped into the controllable set."""
    algo = toppra.algorithm.TOPPRA([constraint], path.spline, gridpoints=grid,
                                   solver_wrapper="seidel")
    for end in (sd_end, 0.5 * sd_end, 0.0):
        K = algo.compute_controllable_sets(end, end)
        if K is None or np.isnan(K).any():
            continue
        x0 = float(np.clip(sd_start ** 2, K[0, 0], K[0, 1]))
        sdd, sd, _ = algo.compute_parameterization(np.sqrt(x0), end)
        if sd is not None and np.isfinite(sd).all():
            return np.asarray(sd, float), np.asarray(sdd, float)
    return None


# -- from path speeds to frames ------------------------------------------------------------

def _time_law(grid: np.ndarray, sd: np.ndarray, fps: float, sub: int = 8):
    """(s_out (T',), s_dense, t_dense): the path time of each output frame k/fps for path
    speeds ``sd`` at ``grid`` (x = sd^2 linear in s between gridpoints, as TOPP-RA assumes).

    The duration is rounded up to whole frames by slowing only where the plan is already
    slowed (in proportion to its delay there), so the timing elsewhere stays the original."""
    x = np.maximum(sd, _SD_MIN) ** 2
    w = np.linspace(0.0, 1.0, sub + 1)[:-1]
    s_d = np.append((grid[:-1, None] + np.diff(grid)[:, None] * w).ravel(), grid[-1])
    x_d = np.append((x[:-1, None] + np.diff(x)[:, None] * w).ravel(), x[-1])
    ds = np.diff(s_d)
    sd_d = np.sqrt(x_d)
    dt = 2 * ds / (sd_d[:-1] + sd_d[1:])
    delay = np.clip(dt - ds, 0.0, None)
    n_out = int(np.ceil(dt.sum() * fps - 1e-6)) + 1
    slack = (n_out - 1) / fps - dt.sum()
    if slack > 0 and delay.sum() > 0:
        dt = dt + slack * delay / delay.sum()
    t_d = np.concatenate([[0.0], np.cumsum(dt)])
    t_d[-1] = (n_out - 1) / fps
    return np.interp(np.arange(n_out) / fps, t_d, s_d), s_d, t_d


def _segments(grid, sd, cap, s_d, t_d, closeness, labels) -> list[dict]:
    """Stretches of the original time line where the path runs slower than it did, with the
    factor (new duration / old) and the limit closest to binding on the slowed gridpoints
    (``closeness`` (N+1, rows), the last row the cap)."""
    slowed = sd < 1.0 - _SLOW
    interval = slowed[:-1] | slowed[1:]
    m = np.concatenate([[False], interval, [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        s0, s1 = float(grid[a]), float(grid[b])
        t0, t1 = np.interp([s0, s1], s_d, t_d)
        inside = np.arange(a, b + 1)
        inside = inside[slowed[inside]]
        use = closeness[inside].max(axis=0)
        if (cap[inside] >= 1.0).all():
            use[-1] = -np.inf  # "cap" binds only where the caller asked for a slow-down
        out.append({"from_s": round(s0, 4), "to_s": round(s1, 4), "factor": round(float((t1 - t0) / (s1 - s0)), 4),
                    "limit": labels[int(np.argmax(use))]})
    return out


# -- measuring -----------------------------------------------------------------------------

def measure(sim: SimRobot, qpos: np.ndarray, fps: float, limits: Limits,
            settings: Settings | None = None) -> dict[str, np.ndarray]:
    """(T, J) ratio to its limit of each joint's "speed", "acceleration" and "torque" on every
    frame of ``qpos`` (T, nq), measured as :mod:`humotion.sim.check` does: finite-difference
    speeds and accelerations, inverse-dynamics torques (damping included) of
    :func:`humotion.sim.dynamics.analyse_feasibility`."""
    settings = settings or default_settings()
    qvel = velocities(sim.model, qpos, fps)
    feas = analyse_feasibility(sim, qpos, fps, settings, qvel=qvel)
    acc = accelerations(qvel, fps)[:, sim.dof_adr]
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"speed": np.nan_to_num(np.abs(feas.speed) / limits.velocity),
                "acceleration": np.nan_to_num(np.abs(acc) / limits.acceleration),
                "torque": np.nan_to_num(np.abs(feas.torque) / limits.torque)}


def _peaks(ratios: dict) -> dict:
    return {k: float(v.max(initial=0.0)) for k, v in ratios.items()}


def _over(ratios: dict) -> np.ndarray:
    """(T,) frames over any limit."""
    return np.any([(v > 1 + _OVER).any(axis=1) for v in ratios.values()], axis=0)


# -- retiming ------------------------------------------------------------------------------

def retime(sim: SimRobot, qpos: np.ndarray, fps: float, limits: Limits | None = None, *,
           cap: np.ndarray | None = None, settings: Settings | None = None, safety: float = 0.95,
           max_rounds: int = 4, grid_per_frame: int = GRID_PER_FRAME, zmp_margin: float | None = None) -> Retimed:
    """Retime the plan ``qpos`` (T, nq) at ``fps`` along its own path; see the module doc.

    Args:
        sim: the robot.
        qpos: (T, nq) model qpos.
        fps: frames per second, of the input and of the output.
        limits: what to respect (default: the check's, :meth:`Limits.of_check`).
        cap: (T,) largest path speed at each input frame, in (0, 1] (default 1: never faster
            than the original); 0.5 makes that part at least twice as slow.
        settings: the check's settings (contact height, smoothing of the torque measurement).
        safety: torque and acceleration limits are used at this fraction of their value.
        max_rounds: solves, each tightening the limits near frames still measured over.
        grid_per_frame: TOPP-RA gridpoints per frame interval.
        zmp_margin: keep the ZMP this far (m) inside the support polygon wherever the CoM is
            (:mod:`humotion.sim.zmp_rows`); None: no balance rows. Frames whose ZMP the check
            still finds outside its tolerance get 1 cm more margin in the next round.
    Returns:
        :class:`Retimed`; ``qpos`` is the input itself when nothing needed changing.
    """
    settings = settings or default_settings()
    limits = limits or Limits.of_check(sim, settings)
    qpos = np.asarray(qpos, float)
    if qpos.ndim != 2 or qpos.shape[1] != sim.model.nq or len(qpos) == 0:
        raise InputError(f"qpos must be (T, {sim.model.nq}) with T >= 1, got {qpos.shape}", field="qpos")
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be positive, got {fps}", field="fps")
    if not 0 < safety <= 1:
        raise InputError(f"safety must be in (0, 1], got {safety}", field="safety")
    T = len(qpos)
    cap = np.ones(T) if cap is None else np.minimum(np.asarray(cap, float), 1.0)
    if cap.shape != (T,) or not (cap > 0).all():
        raise InputError(f"cap must be (T,) = ({T},) positive path speeds", field="cap")
    before = measure(sim, qpos, fps, limits, settings)
    zmp_before = _zmp_over(sim, qpos, fps, settings) if zmp_margin is not None else np.zeros(T, bool)
    same = Retimed(qpos, fps, 1.0, [], np.arange(T) / fps, within_limits=not _over(before).any(),
                   frames_over=int(_over(before).sum()),
                   peak=_peaks(before), peak_before=_peaks(before), frames_before=T,
                   zmp_frames_over=int(zmp_before.sum()))
    if T < 2 or (same.within_limits and not zmp_before.any() and (cap >= 1.0).all()):
        return same
    path = _Path(sim.model, qpos, fps)
    grid = np.linspace(0.0, path.end, max(int(grid_per_frame), 1) * (T - 1) + 1)
    q_grid, ps, pss = path.qpos_at(grid), path.spline(grid, 1), path.spline(grid, 2)
    dyn = _path_dynamics(sim, q_grid, ps, pss, settings)
    cap_g = np.interp(grid, path.knots, cap)
    scale = np.ones(len(grid))
    speed_cap = np.where(np.isfinite(limits.velocity), limits.velocity, np.inf)
    v0 = _tangent_speeds(np.abs(dyn.ps), speed_cap)
    window = max(2.0 / fps, settings.torque_smoothing_s)
    balance = None
    if zmp_margin is not None:
        balance = path_balance(sim, q_grid, ps, grid, settings.contact_height_m)
        margin = np.full(len(grid), float(zmp_margin))
    best, rounds = None, 0
    for _ in range(max_rounds):
        sol = None
        zmp = None if balance is None else balance.rows(margin)[:3]
        for _refine in range(2):  # solve, then again with the tangent at the solution's speeds
            c = _ServoConstraint(dyn, sim.joint_names, limits, scale, v0, cap_g, safety, zmp)
            got = _solve(path, grid, c, float(min(cap_g[0], np.sqrt(c.xbound[0, 1]))),
                         float(min(cap_g[-1], np.sqrt(c.xbound[-1, 1]))))
            rounds += 1
            if got is None:
                break
            sol = (got, c)
            v0 = _tangent_speeds(np.abs(dyn.ps) * got[0][:, None], speed_cap)
        if sol is None:
            break
        (sd, sdd), c = sol
        sd = np.where(sd >= cap_g - _SLOW, cap_g, sd)  # at the cap: exactly the original timing
        s_out, s_d, t_d = _time_law(grid, sd, fps)
        q_new = _within_ranges(sim, path.qpos_at(s_out))
        after = measure(sim, q_new, fps, limits, settings)
        over = _over(after)
        zmp_over = _zmp_over(sim, q_new, fps, settings) if balance is not None else np.zeros(len(q_new), bool)
        u = np.append(sdd, sdd[-1:] if len(sdd) else 0.0)
        close, labels = c.closeness(u, sd ** 2)
        result = Retimed(q_new, fps, len(q_new) / T, _segments(grid, sd, cap_g, s_d, t_d, close, labels),
                         s_out, within_limits=not over.any(), frames_over=int(over.sum()), peak=_peaks(after),
                         peak_before=_peaks(before), frames_before=T, rounds=rounds,
                         zmp_frames_over=int(zmp_over.sum()))
        if best is None or _worse(best, result):
            best = result
        if not over.any() and not zmp_over.any():
            break
        tightened = False
        if over.any():
            near = np.abs(grid[:, None] - s_out[over][None, :]).min(axis=1) <= window
            near &= ~c.static.any(axis=1)  # tightening cannot help a static overload
            scale[near] *= TIGHTEN
            tightened |= bool(near.any())
        if zmp_over.any():
            near = np.abs(grid[:, None] - s_out[zmp_over][None, :]).min(axis=1) <= window
            margin[near] += 0.01
            tightened |= bool(near.any())
        if not tightened:
            break
    if best is None:
        note = "TOPP-RA found no parameterisation of this path within the limits"
        if (cap < 1.0).any():
            # The caller asked for it slower: at least that, at the cap's own pace (the repair's
            # slow-down around a fall did nothing where the limits had no solution: the G1's bow).
            return _at_cap(sim, path, grid, cap_g, qpos, fps, limits, settings, before, rounds,
                           note + "; slowed to the requested cap only")
        return replace(same, rounds=rounds, note=note)
    best.note = _static_note(grid, c)
    if not best.segments and len(best.qpos) == T:  # nothing slowed after all
        return replace(same, rounds=best.rounds, note=best.note)
    return best


def _at_cap(sim, path, grid, cap_g, qpos, fps, limits, settings, before, rounds, note) -> Retimed:
    """The path run at exactly the path speed ``cap_g`` (gridpoints), measured; ``note`` says why."""
    s_out, s_d, t_d = _time_law(grid, cap_g, fps)
    q_new = _within_ranges(sim, path.qpos_at(s_out))
    after = measure(sim, q_new, fps, limits, settings)
    over = _over(after)
    closeness = np.zeros((len(grid), 1))
    segments = _segments(grid, cap_g, cap_g, s_d, t_d, closeness, ["cap"])
    return Retimed(q_new, fps, len(q_new) / len(qpos), segments, s_out, within_limits=not over.any(),
                   frames_over=int(over.sum()), peak=_peaks(after), peak_before=_peaks(before),
                   frames_before=len(qpos), rounds=rounds, note=note)


def _static_note(grid: np.ndarray, c: _ServoConstraint) -> str:
    """What timing could not fix: joints over their torque limit even at rest on the path."""
    over = c.static.any(axis=0)
    if not over.any():
        return ""
    at = grid[c.static.any(axis=1)]
    return (f"{', '.join(c.static_joints[over])} over the torque limit even at rest on the path "
            f"between t={at.min():.2f}s and t={at.max():.2f}s (original time): timing cannot fix that")


def _within_ranges(sim: SimRobot, qpos: np.ndarray) -> np.ndarray:
    """``qpos`` with the joints clipped to their ranges: the spline between frames can overshoot
    a frame at a range end by a little; the plan's own frames are inside."""
    m = sim.model
    joints = [m.joint(n).id for n in sim.joint_names]
    lim = np.array([bool(m.jnt_limited[j]) for j in joints])
    adr = sim.qpos_adr[lim]
    qpos[:, adr] = np.clip(qpos[:, adr], m.jnt_range[np.array(joints)[lim], 0], m.jnt_range[np.array(joints)[lim], 1])
    return qpos


def _tangent_speeds(speed: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """(N+1, J) tangent speeds of the torque-speed bound: the given speeds, at most the speed
    limit, at least 5 % of it (a tangent at a crawl would forbid any faster motion)."""
    lim = np.where(np.isfinite(limit), limit, np.maximum(speed.max(initial=0.0), 1.0))
    return np.clip(speed, 0.05 * lim, lim)


def _worse(a: Retimed, b: Retimed) -> bool:
    """True when ``a`` is a worse outcome than ``b``: more frames over a limit (the ZMP's
    included), else longer."""
    return (a.frames_over + a.zmp_frames_over, a.stretch) > (b.frames_over + b.zmp_frames_over, b.stretch)


def _zmp_over(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings) -> np.ndarray:
    """(T,) frames whose ZMP the check finds outside its tolerance while the CoM is inside it
    (where the CoM is outside too, timing cannot help)."""
    bal = analyse_balance(sim, qpos, fps, settings)
    tol = settings.zmp_margin_m
    return (bal.zmp_margin < tol) & (bal.com_margin >= tol)


def retime_motion(robot_motion, robot, *, playback: bool = True, settings: Settings | None = None,
                  zmp_margin: float | None = 0.0):
    """Retime a RobotMotion on ``robot`` (a Robot, name, MJCF path or SimRobot) so it respects
    the robot config's limits (``playback``: its playback speed and acceleration limits;
    else its servo speeds) and the check's torque limits, and keeps its ZMP ``zmp_margin``
    (m; None: not at all) inside the feet, slowing it only where they force.

    Returns:
        (RobotMotion, info): the input itself when nothing changed, else the retimed motion
        with ``meta["retimed"]`` (the info) and ``meta["source_time_s"]`` (original time of each
        frame, composed with the input's own when it has one); info is
        :meth:`Retimed.info` plus "source_time_s" (T',) and "limits" ("playback" / "servo" / "check").
    """
    from humotion.sim.scene import build_sim_robot

    sim = build_sim_robot(robot, settings)
    config_robot = _config_robot(robot)
    if config_robot is not None:
        limits, kind = Limits.of_robot(sim, config_robot, playback, settings), "playback" if playback else "servo"
    else:
        limits, kind = Limits.of_check(sim, settings), "check"
    r = retime(sim, sim.model_qpos(robot_motion), robot_motion.fps, limits, settings=settings, zmp_margin=zmp_margin)
    src = source_times_of(robot_motion, r.source_time_s)
    info = dict(r.info(), limits=kind, source_time_s=src)
    if not r.changed:
        return robot_motion, info
    meta = dict(robot_motion.meta, retimed=r.info(), source_time_s=np.round(src, 5).tolist())
    return sim.robot_motion(r.qpos, robot_motion.fps, meta=meta), info


def source_times_of(robot_motion, source_time_s: np.ndarray) -> np.ndarray:
    """(T',) times ``source_time_s`` (T',) in ``robot_motion`` mapped on to the time line it
    came from (its own ``meta["source_time_s"]``, when it was itself slowed), seconds."""
    src = np.asarray(source_time_s, float)
    prior = robot_motion.meta.get("source_time_s")
    if prior is None or len(prior) != robot_motion.num_frames:
        return src
    return np.interp(src, np.arange(robot_motion.num_frames) / robot_motion.fps, np.asarray(prior, float))


def _config_robot(robot):
    """The retarget stage's Robot (with its config's limits) for ``robot``, or None (a SimRobot,
    an MjModel, an MJCF without a config: the check's limits apply)."""
    if hasattr(robot, "acceleration_limits") and hasattr(robot, "config"):
        return robot
    if not isinstance(robot, (str, os.PathLike)):
        return None
    from humotion.retarget.robots import load_robot

    try:
        return load_robot(str(robot))
    except ConfigError:
        return None
