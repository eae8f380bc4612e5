r"""The antagonistic pair tracked in closed loop at 1 kHz (docs/testbed.md §8).

Sensing — what such a device has: an encoder on each motor (the single rig's, 4096 counts/rev) and
an encoder on the joint, no load cells. The joint encoder's count is ``joint_step`` rad, by default
18 µm / ρ (1.44 mrad, ≈ 4363 counts/rev on the reference pulley): at each string it resolves what the
single rig's linear encoder does, so each side's estimator sees the measurement noise it was designed
for. The firmware reads the floor count at the centre of its cell and obtains both contractions
through E20, X_i = X⁰ + e_i ρ q̂_m (e₁ = +1, e₂ = −1): Ẋ_i is never differenced, it comes from
each side's estimator.

Estimator — the single rig's disturbance-augmented steady-state Kalman filter generalized to the
pair (:mod:`.pair_kalman`: the same :class:`~.kalman.KalmanEstimator` settings, design and run, on
the pair's plant, both motor encoders and the joint encoder): one estimate (θ̂₁, ω̂₁, θ̂₂, ω̂₂, q̂, q̂̇),
from which each side's X̂_i = X⁰ + e_i ρ q̂ and V̂_i = e_i ρ q̂̇ follow by E20.

Control — each motor runs E17 on its own string, u_i = τ*_i + g_i(X̂_i) · (r_i − x̂_i),
r_i = (θ*_i, θ̇*_i, X*_i, Ẋ*_i) and τ*_i from the pair plan (:class:`~tsa_topp.pair.PairTrajectory`),
g_i the reference gains with string i's J (:class:`~.controller.ReferenceGains`); one sample of delay,
zero-order hold, 1 kHz, as the single loop (:mod:`.simulate`). While the reference is at rest the
feedforward is E21 at rest with every friction sign 0 and the least co-contraction that holds the
joint (T₁ − T₂ = G₀ sin q / ρ, the lower tension at T_min): the holding torques, as on the single rig. The loop starts at rest at the start with
the strings stretched to those tensions.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from tsa_topp import InvalidParameterError
from tsa_topp.checks import require_number
from tsa_topp.pair import PairParams, PairTrajectory
from tsa_topp.pair.model import SIDES, string_torque, tension_difference

from .controller import CONTROL_PERIOD, DEFAULT_ESTIMATOR, DEFAULT_UNITS, ReferenceGains
from .kalman import ENCODER_COUNTS, KalmanEstimator, LINEAR_RESOLUTION
from .metrics import BAND_FRACTION, settling_time
from .pair_kalman import design_pair_kalman
from .pair_plant import PairPlant, PairPlantConfig, PairPlantState
from .simulate import DEFAULT_HOLD, quantizer, sequence_holds

__all__ = ["PairSensors", "PairTrackingResult", "PairTrackingMetrics", "track_pair", "track_pair_sequence",
           "pair_metrics", "pair_rig", "REFERENCE_PAIR_MOVES_DEG"]

#: The reference pair's moves (spec §5.3): −45° → +45° and back [deg].
REFERENCE_PAIR_MOVES_DEG = ((-45.0, 45.0), (45.0, -45.0))


@dataclass(frozen=True)
class PairSensors:
    """Both motor encoders, the joint encoder and the firmware's estimate.

    Parameters
    ----------
    counts_per_rev : int — counts per revolution of each motor encoder (0 = ideal)
    joint_step : float or None — joint encoder count [rad]; None: 18 µm / ρ (see the module docstring); 0 = ideal
    estimator : KalmanEstimator — the settings of the pair's Kalman filter (:mod:`.pair_kalman`)
    """

    counts_per_rev: int = ENCODER_COUNTS
    joint_step: float | None = None
    estimator: KalmanEstimator = DEFAULT_ESTIMATOR

    def __post_init__(self) -> None:
        require_number("PairSensors.counts_per_rev", self.counts_per_rev, 0.0)
        if self.joint_step is not None:
            require_number("PairSensors.joint_step", self.joint_step, 0.0, unit="rad")
        if not isinstance(self.estimator, KalmanEstimator):
            raise InvalidParameterError(f"PairSensors.estimator must be a KalmanEstimator (the pair's filter), "
                                        f"got {type(self.estimator).__name__}")

    @property
    def theta_step(self) -> float:
        """Motor angle per count [rad] (0 = ideal)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    def joint_count(self, pp: PairParams) -> float:
        """The joint encoder's count [rad] on the pair ``pp``."""
        return LINEAR_RESOLUTION / pp.pulley_radius if self.joint_step is None else float(self.joint_step)


@dataclass(frozen=True)
class PairTrackingMetrics:
    """Metrics of one tracked pair move; joint quantities from the true q(t), per-side ones suffixed _1/_2.

    ``settling_time_s``: first time after which |q − q_f| stays within ``band_rad`` = max(2 % |Δq|,
    two joint-encoder counts) to the end of the record (NaN, ``settled`` False, if outside at the end);
    ``overshoot_pct``: 100 max(0, max (q − q_f) sgn Δq) / |Δq|; ``slack_time_i_s``: time with T_i = 0;
    ``tension_min_i_N``/``tension_max_i_N`` at integrator resolution; ``energy_i_J`` = ∫|τ_i θ̇_i| dt,
    ``energy_J`` their sum (the integral of E19 for the pair); ``max_tracking_error_rad`` max |q − q*|.
    """

    planned_tf_s: float
    settling_time_s: float
    settled: bool
    band_rad: float
    overshoot_pct: float
    max_tracking_error_rad: float
    tension_min_1_N: float
    tension_min_2_N: float
    tension_max_1_N: float
    tension_max_2_N: float
    slack_time_1_s: float
    slack_time_2_s: float
    torque_min_1_Nm: float
    torque_max_1_Nm: float
    torque_min_2_Nm: float
    torque_max_2_Nm: float
    rms_power_1_W: float
    rms_power_2_W: float
    energy_1_J: float
    energy_2_J: float
    energy_J: float
    record_s: float

    def as_dict(self) -> dict:
        """JSON-ready dict; non-finite numbers become None."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass
class PairTrackingResult:
    """Time series of one tracked pair move; sample k at t[k] = k T_s.

    Attributes
    ----------
    t [s]; q [rad], qd [rad/s] (true), q_ref, qd_ref [rad, rad/s] (plan), q_meas [rad] (joint reading);
    per side, shape (n, 2) with column i − 1 for side i: theta, omega (true), theta_ref, omega_ref,
    theta_est, omega_est, X_est [m], V_est [m/s], torque_ff, command, torque (applied over
    [t_k, t_{k+1})) [N·m], tension (at t_k), tension_min, tension_max [N], slack_time [s];
    trajectory, plant, sensors, gains (label), wall_time_s, metrics, final_state, final_command
    (the commands of the last sample), final_estimate (the running estimator).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    q_meas: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    theta_ref: np.ndarray
    omega_ref: np.ndarray
    theta_est: np.ndarray
    omega_est: np.ndarray
    X_est: np.ndarray
    V_est: np.ndarray
    torque_ff: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    tension: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    slack_time: np.ndarray
    trajectory: PairTrajectory = field(repr=False)
    plant: PairPlantConfig = field(repr=False)
    sensors: PairSensors = field(repr=False)
    gains: str = ""
    wall_time_s: float = 0.0
    metrics: Any = None
    final_state: PairPlantState | None = field(default=None, repr=False)
    final_command: tuple[float, float] = (math.nan, math.nan)
    final_estimate: Any = field(default=None, repr=False)

    @property
    def power(self) -> np.ndarray:
        """Each motor's mechanical power τ_i ω_i [W], shape (n, 2)."""
        return self.torque * self.omega

    @property
    def duration(self) -> float:
        """Length of the record [s]."""
        return float(self.t[-1] + (self.t[1] - self.t[0]))


def pair_metrics(res: PairTrackingResult, band: float | None = None) -> PairTrackingMetrics:
    """Every metric of one :class:`PairTrackingResult` (definitions: :class:`PairTrackingMetrics`)."""
    tr = res.trajectory.transition
    step = abs(tr.delta)
    if band is None:
        band = max(BAND_FRACTION * step, 2.0 * res.sensors.joint_count(tr.params))
    if not band > 0:
        raise InvalidParameterError(f"settling band = {band} rad must be > 0")
    ts = settling_time(res.t, res.q, tr.goal, band)
    dt = float(res.t[1] - res.t[0])
    p = res.power
    e = np.sum(np.abs(p), axis=0) * dt
    return PairTrackingMetrics(
        planned_tf_s=res.trajectory.duration, settling_time_s=ts, settled=math.isfinite(ts), band_rad=float(band),
        overshoot_pct=float(100.0 * max(0.0, np.max((res.q - tr.goal) * tr.direction)) / step),
        max_tracking_error_rad=float(np.max(np.abs(res.q - res.q_ref))),
        tension_min_1_N=float(np.min(res.tension_min[:, 0])), tension_min_2_N=float(np.min(res.tension_min[:, 1])),
        tension_max_1_N=float(np.max(res.tension_max[:, 0])), tension_max_2_N=float(np.max(res.tension_max[:, 1])),
        slack_time_1_s=float(np.sum(res.slack_time[:, 0])), slack_time_2_s=float(np.sum(res.slack_time[:, 1])),
        torque_min_1_Nm=float(np.min(res.torque[:, 0])), torque_max_1_Nm=float(np.max(res.torque[:, 0])),
        torque_min_2_Nm=float(np.min(res.torque[:, 1])), torque_max_2_Nm=float(np.max(res.torque[:, 1])),
        rms_power_1_W=float(np.sqrt(np.mean(p[:, 0] ** 2))), rms_power_2_W=float(np.sqrt(np.mean(p[:, 1] ** 2))),
        energy_1_J=float(e[0]), energy_2_J=float(e[1]), energy_J=float(e[0] + e[1]), record_s=res.duration)


def _rest_torques(traj: PairTrajectory, at_goal: bool) -> tuple[tuple[float, float], tuple[float, float]]:
    """((τ₁, τ₂) [N·m], (T₁, T₂) [N]) holding the plan's end at rest with every friction sign 0 and
    the least co-contraction (the lower tension at its T_min), as the plans choose their free tension."""
    tr = traj.transition
    pp = tr.params
    q = tr.goal if at_goal else tr.start
    D = float(tension_difference(pp, q, 0.0, 0.0, 0.0))   # T₁ − T₂ at rest: G₀ sin q / ρ
    T2 = max(tr.limits.side_2.min_tension, tr.limits.side_1.min_tension - D)
    T1 = T2 + D
    taus = tuple(float(string_torque(p, pp.rest_contraction + e * pp.pulley_radius * q, 0.0, 0.0, T, 0.0))
                 for p, e, T in zip(pp.strings, SIDES, (T1, T2)))
    return taus, (T1, T2)


def pair_rig(rig: Any, params: PairParams | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`track_pair` that run the single rig's unknowns (a :class:`~.facts.Rig`:
    gain reading, estimator, ζ_s, stiffness, Coulomb scale, stiction, reaction) on the pair ``params``."""
    pp = params or PairParams()
    plant = PairPlantConfig(params=pp, stiffness_scale=rig.stiffness_scale, damping_ratio=rig.damping_ratio,
                            stiction_ratio=rig.stiction_ratio, coulomb_scale=rig.coulomb_scale, reaction=rig.reaction)
    return {"plant": plant, "sensors": PairSensors(estimator=rig.sensors().estimator), "units": rig.units}


def track_pair(trajectory: PairTrajectory, plant: PairPlantConfig | None = None, sensors: PairSensors | None = None,
               units: str = DEFAULT_UNITS, hold: float = DEFAULT_HOLD, period: float = CONTROL_PERIOD,
               band: float | None = None, initial_state: PairPlantState | None = None,
               initial_command: tuple[float, float] | None = None, initial_estimate: Any = None) -> PairTrackingResult:
    """Track a pair plan in closed loop on the simulated pair (see the module docstring).

    Parameters
    ----------
    trajectory : PairTrajectory — the plan (its transition's params are the identified ones: the
        controller's and the estimators' model; the plant's are ``plant.params``)
    plant : PairPlantConfig, optional — default: the single rig's default unknowns on the plan's pair
    sensors : PairSensors, optional
    units : str — reading of the E17 gains (:data:`~.controller.UNIT_READINGS`)
    hold : float — time simulated after t_f [s]; period : float — control period [s]
    band : float, optional — settling band [rad]
    initial_state, initial_command, initial_estimate — continue a previous run (:func:`track_pair_sequence`)

    Returns
    -------
    PairTrackingResult, with ``metrics`` (:func:`pair_metrics`).

    Raises
    ------
    InvalidParameterError — negative hold, non-positive period, unknown gain units.
    tsa_topp.analysis.testbed.plant.SimulationError — the plant left its valid range.
    """
    require_number("hold", hold, 0.0, unit="s")
    require_number("period", period, 0.0, strict=True, unit="s")
    tr = trajectory.transition
    pp = tr.params
    cfg = plant or PairPlantConfig(params=pp)
    sens = sensors or PairSensors()
    laws = [ReferenceGains(units=units, params=p) for p in pp.strings]
    pl = PairPlant(cfg)
    n = int(math.ceil((trajectory.duration + hold) / period - 1e-9)) + 1
    t = np.arange(n) * period
    ref = trajectory.evaluate(t)
    ff = np.column_stack([ref.torque_1, ref.torque_2])
    (h1, h2), _ = _rest_torques(trajectory, True)
    (s1, s2), t_start = _rest_torques(trajectory, False)
    rest = t >= trajectory.duration
    ff[rest] = (h1, h2)
    ff_prev = [s1, s2]
    s = initial_state.copy() if initial_state is not None else pl.rest_state(tr.start, t_start)
    w = list(ff_prev) if initial_command is None else [float(v) for v in initial_command]

    th_step, jstep = sens.theta_step, sens.joint_count(pp)
    qth, qq = quantizer(th_step), quantizer(jstep)
    rho, x0 = pp.pulley_radius, pp.rest_contraction
    est = initial_estimate
    if est is None:
        est = design_pair_kalman(sens.estimator, pp, float(period), th_step, jstep).start(
            (qth(s.theta_1), qth(s.theta_2), qq(s.q)))
    refs = [[getattr(ref, f"{k}_{i}").tolist() for k in ("theta", "theta_dot", "X", "Xd")] for i in (1, 2)]
    ffl = ff.tolist()
    rows = np.empty((n, 28))
    t0 = time.perf_counter()
    for k in range(n):
        q_m = qq(s.q)
        xh = est.correct((qth(s.theta_1), qth(s.theta_2), q_m))
        row = rows[k]
        v = [0.0, 0.0]
        for j, e in enumerate(SIDES):
            th_e, om_e = float(xh[2 * j]), float(xh[2 * j + 1])
            x_e, v_e = x0 + e * rho * float(xh[4]), e * rho * float(xh[5])   # E20 on the joint estimate
            g = laws[j](x_e)
            r = refs[j]
            v[j] = (ffl[k][j] + g[0] * (r[0][k] - th_e) + g[1] * (r[1][k] - om_e) + g[2] * (r[2][k] - x_e)
                    + g[3] * (r[3][k] - v_e) + g[4] * (ff_prev[j] - w[j]))
            row[10 + j], row[12 + j], row[14 + j], row[16 + j] = th_e, om_e, x_e, v_e
        est.predict(w)        # the estimator's model sees the torques applied over this period
        row[0], row[1], row[2] = s.q, s.qd, q_m
        row[3], row[4], row[5], row[6] = s.theta_1, s.theta_2, s.omega_1, s.omega_2
        row[7], row[8] = v
        st = pl.step(s, w, period)
        row[18], row[19] = st.torque
        row[20], row[21] = st.tension_start
        row[22], row[23] = st.tension_min
        row[24], row[25] = st.tension_max
        row[26], row[27] = st.slack_time
        w, ff_prev = v, ffl[k]
    wall = time.perf_counter() - t0
    c = rows
    res = PairTrackingResult(
        t=t, q=c[:, 0].copy(), qd=c[:, 1].copy(), q_ref=ref.q, qd_ref=ref.qd, q_meas=c[:, 2].copy(),
        theta=c[:, 3:5].copy(), omega=c[:, 5:7].copy(),
        theta_ref=np.column_stack([ref.theta_1, ref.theta_2]), omega_ref=np.column_stack([ref.theta_dot_1, ref.theta_dot_2]),
        theta_est=c[:, 10:12].copy(), omega_est=c[:, 12:14].copy(), X_est=c[:, 14:16].copy(), V_est=c[:, 16:18].copy(),
        torque_ff=ff, command=c[:, 7:9].copy(), torque=c[:, 18:20].copy(), tension=c[:, 20:22].copy(),
        tension_min=c[:, 22:24].copy(), tension_max=c[:, 24:26].copy(), slack_time=c[:, 26:28].copy(),
        trajectory=trajectory, plant=cfg, sensors=sens, gains=laws[0].label, wall_time_s=wall)
    res.final_state = s.copy()
    res.final_command = (float(w[0]), float(w[1]))
    res.final_estimate = est
    res.metrics = pair_metrics(res, band=band)
    return res


def track_pair_sequence(trajectories: Sequence[PairTrajectory], holds: float | Sequence[float] = DEFAULT_HOLD,
                        **options: Any) -> list[PairTrackingResult]:
    """Track a chain of pair plans as one continuous run (state, last command and both estimators carried on).

    Raises
    ------
    InvalidParameterError — an empty sequence, ``holds`` of the wrong length, or a plan that does not
        start where the previous one ends (more than 1 µrad apart).
    """
    trajs = list(trajectories)
    hs = sequence_holds("track_pair_sequence", trajs, holds)
    for i in range(1, len(trajs)):
        a, b = trajs[i - 1].transition.goal, trajs[i].transition.start
        if abs(a - b) > 1e-6:
            raise InvalidParameterError(f"trajectory {i + 1} starts at {b:g} rad but trajectory {i} ends at {a:g} rad")
    out: list[PairTrackingResult] = []
    state = command = estimate = None
    for traj, h in zip(trajs, hs):
        res = track_pair(traj, hold=h, initial_state=state, initial_command=command, initial_estimate=estimate,
                         **options)
        out.append(res)
        state, command, estimate = res.final_state, res.final_command, res.final_estimate
    return out
