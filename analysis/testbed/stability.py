r"""Linearized stability of plant + E17 controller about rest, with python-control.

At rest at contraction X₀ (θ₀ = θ(X₀), T = T_ref) the plant of :mod:`tsa_topp.analysis.testbed.plant` is linearized
by central differences of its own equations (friction and saturation left out: Coulomb friction has
no linearization, stiction only helps at rest; quantization is not linear either):

    ẋ = A x + B u,   x = [δθ, δω, δX, δV]

The digital loop: ZOH at T_s = 1 ms (``ct.c2d``), one sample of delay as an extra state w (the
command applied now is the one computed at the previous sample), the firmware's velocity estimate
(:class:`~tsa_topp.analysis.testbed.estimators.VelocityEstimator`: its own state-space matrices, one copy per
encoder, the same ones the simulation runs) and the gains g(X₀):

    x_{k+1} = A_d x_k + B_d w_k,   w_{k+1} = v_k,   v_k = −g · [θ_k, ω̂_k, X_k, V̂_k, w_k]

Reported per X₀: closed-loop poles (z), damping ratio and natural frequency of the dominant
(largest |z|: with the reference gains a slow real pole, ζ = 1) and of the least-damped mode
(:func:`least_damped`, the one that rings), the margins of the loop broken at the torque input (L = −C·P, gain margin as a
factor, phase margin in degrees), and the continuous ideal-feedback poles for comparison.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import control as ct
import numpy as np

from tsa_topp import TSAParams

from .controller import CONTROL_PERIOD, UNIT_READINGS, Estimator, ReferenceGains, ScheduledGains, Sensors
from .linear import discrete_delay_plant, discrete_plant, linearize_plant
from .plant import PlantConfig

__all__ = [
    "linearize_plant", "discrete_plant", "controller_ss", "analyze_point", "LoopAnalysis",
    "stability_sweep", "StabilitySweep", "lqr_schedule", "DEFAULT_SWEEP_MM", "linear_initial_response",
    "gain_range", "calibration_table", "least_damped", "closed_loop_matrix", "worst_radius",
]

DEFAULT_SWEEP_MM = (1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 16.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.7)


def sweep_grid(X_grid=None) -> np.ndarray:
    """Contractions of a sweep [m], shape (K,): ``X_grid`` as given, else DEFAULT_SWEEP_MM in metres."""
    return np.asarray(X_grid if X_grid is not None else np.array(DEFAULT_SWEEP_MM) * 1e-3, dtype=float)
_MARGIN_POINTS = 2000


def controller_ss(g: Sequence[float], estimator: Estimator, period: float = CONTROL_PERIOD,
                  X0: float = 20e-3, params: TSAParams | None = None) -> ct.StateSpace:
    """Discrete feedback part of the controller at X₀ [m]: inputs (θ, X, w), output v (deviations).

    The estimator's own linear system (``estimator.loop_matrices``: a velocity filter per encoder,
    or the Kalman filter with its model of the design ``params``) followed by the gains:
    v = −g · [θ̂, ω̂, X̂, V̂, w].
    """
    Ae, Be, Ce, De = estimator.loop_matrices(X0, period, params or TSAParams())
    gx, kw = np.asarray(g[:4], dtype=float)[None, :], float(g[4])
    D = -(gx @ De)
    D[0, 2] -= kw
    return ct.ss(Ae, Be, -(gx @ Ce), D, period, inputs=["theta", "X", "w"], outputs=["v"])


def least_damped(poles: np.ndarray, period: float = CONTROL_PERIOD) -> tuple[float, float]:
    """(ζ, ω_n [rad/s]) of the least-damped discrete pole, mapped by s = ln(z) / T_s.

    Poles at z ≈ 0 (pure delays, shift registers) have no continuous counterpart and are skipped;
    a negative real z maps to an oscillation at the Nyquist frequency. The dominant (largest |z|)
    pole of this loop is usually real and slow (ζ = 1), which says nothing about ringing: this is
    the mode that rings longest per cycle.
    """
    z = np.asarray(poles, dtype=complex)
    z = z[np.abs(z) > 1e-6]
    if z.size == 0:
        return 1.0, 0.0
    s = np.log(z) / period
    wn = np.abs(s)
    zeta = np.where(wn > 0, -s.real / np.where(wn > 0, wn, 1.0), 1.0)
    i = int(np.argmin(zeta))
    return float(zeta[i]), float(wn[i])


def _freq_response(sys: ct.StateSpace, z: np.ndarray) -> np.ndarray:
    """SISO C (zI − A)⁻¹ B + D at the points z, shape (m,), by one batched solve."""
    n = sys.nstates
    M = z[:, None, None] * np.eye(n)[None] - sys.A[None]
    x = np.linalg.solve(M, np.broadcast_to(sys.B.astype(complex), (z.size, n, 1)))
    return (sys.C @ x)[:, 0, 0] + sys.D[0, 0]


def _phase_margin(H: np.ndarray) -> float:
    """Smallest angular distance of L(e^{jωT}) from −180° (mod 360°) at the gain crossovers [deg].

    ct.stability_margins measures it on its unwrapped phase, which here starts near +360° at low
    frequency and so reported −132° at 50.7 mm for a crossover at +48° (132° from ±180°) while the
    closed loop is stable; the distance mod 360° is the phase change (lag or lead) the loop
    tolerates. inf when |L| never crosses 1. Stability itself is judged by the poles.
    """
    m = np.abs(H)
    idx = np.flatnonzero(np.diff(np.sign(m - 1.0)) != 0)
    if idx.size == 0:
        return float("inf")
    phase = np.degrees(np.angle(H[idx]))          # in (−180, 180]
    return float(np.min(180.0 - np.abs(phase)))


@dataclass(frozen=True)
class LoopAnalysis:
    """Linearized closed loop at one contraction.

    Attributes
    ----------
    X0 : float — contraction [m]
    poles : ndarray (complex) — discrete closed-loop poles z (loop with ZOH, delay, filter)
    stable : bool — all |z| < 1
    spectral_radius : float — max |z|
    wn, zeta : float — natural frequency [rad/s] and damping ratio of the dominant (largest |z|) mode
    zeta_least, wn_least : float — damping ratio and natural frequency [rad/s] of the least-damped
        mode (:func:`least_damped`): the one that says how much the loop rings
    gain_margin : float — factor (inf when no phase crossover); phase_margin : float [deg]
        (:func:`_phase_margin`: distance from −180° mod 360°)
    continuous_poles : ndarray — poles of the ideal continuous loop (no delay, true velocities) [1/s]
    closed_loop : ct.StateSpace — discrete closed loop, input v-disturbance, outputs θ, X, w
    """

    X0: float
    poles: np.ndarray
    stable: bool
    spectral_radius: float
    wn: float
    zeta: float
    gain_margin: float
    phase_margin: float
    continuous_poles: np.ndarray
    closed_loop: ct.StateSpace = field(repr=False)
    zeta_least: float = float("nan")
    wn_least: float = float("nan")


GainLaw = Callable[[float], Sequence[float]]


def _loop_parts(X0, gains, config, sensors, period, design=None):
    """The linear loop's parts; ``design`` are the parameters the controller and estimator were
    designed with (default: the plant's — they differ under model error)."""
    design = design or (config or PlantConfig()).params
    gains = gains or ReferenceGains(params=design)
    sensors = sensors or Sensors()
    g = np.asarray(gains(X0), dtype=float)
    sys_c = linearize_plant(X0, config)
    pd = discrete_plant(sys_c, period)
    return sys_c, pd, controller_ss(g, sensors.estimator, period, X0, design), g


def closed_loop_matrix(X0: float, gains: GainLaw | None = None, config: PlantConfig | None = None,
                       sensors: Sensors | None = None, period: float = CONTROL_PERIOD,
                       design: TSAParams | None = None) -> np.ndarray:
    """State matrix of the digital closed loop at X₀ [m], shape (5 + n_e, 5 + n_e): plant with ZOH
    and delay (θ, ω, X, V, w), then the estimator's n_e states; the same loop as
    :func:`analyze_point` (``ct.feedback``) assembled with numpy alone, for sweeps.

    ``design`` are the parameters the gains and estimator were designed with (default: the plant's).
    """
    cfg = config or PlantConfig()
    design = design or cfg.params
    g = np.asarray((gains or ReferenceGains(params=design))(X0), dtype=float)
    Ap, Bp = discrete_delay_plant(X0, cfg, period)
    Ae, Be, Ce, De = (sensors or Sensors()).estimator.loop_matrices(X0, period, design)
    gx = g[None, :4]
    Dk = -(gx @ De)                     # v = Ck ξ + Dk y,  y = (θ, X, w) = states 0, 2, 4
    Dk[0, 2] -= g[4]
    Ck = -(gx @ Ce)
    Cp = np.zeros((3, 5))
    Cp[0, 0] = Cp[1, 2] = Cp[2, 4] = 1.0
    n = Ae.shape[0]
    A = np.zeros((5 + n, 5 + n))
    A[:5, :5] = Ap + Bp @ Dk @ Cp
    A[:5, 5:] = Bp @ Ck
    A[5:, :5] = Be @ Cp
    A[5:, 5:] = Ae
    return A


def _radius(X0, gains, config, sensors, period: float = CONTROL_PERIOD, design=None) -> float:
    """Spectral radius of the digital closed loop (poles only, no margins)."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(X0, gains, config, sensors, period, design)))))


def worst_radius(gains: GainLaw | None = None, config: PlantConfig | None = None, sensors: Sensors | None = None,
                 X_grid: Sequence[float] | None = None, design: TSAParams | None = None) -> tuple[float, np.ndarray]:
    """(max over the grid, per-point) spectral radius of the digital loop over ``X_grid`` [m]
    (default 1 mm … 0.3 L): < 1 is F1 of docs/testbed.md, stable over the stroke."""
    r = np.array([_radius(x, gains, config, sensors, CONTROL_PERIOD, design) for x in sweep_grid(X_grid)])
    return float(np.max(r)), r


def analyze_point(X0: float, gains: GainLaw | None = None, config: PlantConfig | None = None,
                  sensors: Sensors | None = None, period: float = CONTROL_PERIOD) -> LoopAnalysis:
    """Linearize and analyse the digital loop at rest at X₀ [m] (see module docstring)."""
    sys_c, pd, kc, g = _loop_parts(X0, gains, config, sensors, period)
    cl = ct.feedback(pd, kc, sign=1)
    poles = np.asarray(ct.poles(cl))
    rho = float(np.max(np.abs(poles)))
    dom = poles[np.argmax(np.abs(poles))]
    s = np.log(dom + 0j) / period
    wn = float(abs(s))
    zeta = float(-s.real / wn) if wn > 0 else 1.0
    loop = -(kc * pd)  # broken at the torque command: v → (θ, X, w) → v
    # Margins from a dense frequency response: on the state-space loop ct.stability_margins falls
    # back to a coarse method here and reported a spurious crossing (gm 0.68 at 30 mm where the
    # closed-loop poles stay stable for gains ×0.01…×3.3); on this grid it agrees with gain_range.
    w = np.logspace(-1, np.log10(np.pi / period * 0.99999), _MARGIN_POINTS)
    H = _freq_response(loop, np.exp(1j * w * period))
    gm, *_ = ct.stability_margins(ct.frd(H, w))
    pm = _phase_margin(H)
    kx = g[:4]
    cont = np.linalg.eigvals(sys_c.A - sys_c.B @ kx[None, :])
    zl, wl = least_damped(poles, period)
    return LoopAnalysis(float(X0), poles, rho < 1.0, rho, wn, zeta, float(gm), float(pm), cont, cl, zl, wl)


@dataclass(frozen=True)
class StabilitySweep:
    """:func:`analyze_point` over a grid of contractions; arrays of shape (n,)."""

    X0: np.ndarray
    stable: np.ndarray
    spectral_radius: np.ndarray
    wn: np.ndarray
    zeta: np.ndarray
    gain_margin: np.ndarray
    phase_margin: np.ndarray
    points: tuple[LoopAnalysis, ...] = field(repr=False)

    @property
    def zeta_least(self) -> np.ndarray:
        """Damping ratio of the least-damped mode at each point, shape (n,)."""
        return np.array([p.zeta_least for p in self.points])

    @property
    def wn_least(self) -> np.ndarray:
        """Natural frequency of the least-damped mode at each point [rad/s], shape (n,)."""
        return np.array([p.wn_least for p in self.points])

    @property
    def all_stable(self) -> bool:
        return bool(np.all(self.stable))

    def records(self) -> list[dict]:
        """One dict per point with unit-named keys (for JSON and tables)."""
        return [
            {"X0_mm": float(p.X0 * 1e3), "stable": bool(p.stable), "spectral_radius": p.spectral_radius,
             "wn_rad_s": p.wn, "zeta": p.zeta, "zeta_least": p.zeta_least, "wn_least_rad_s": p.wn_least,
             "gain_margin": p.gain_margin, "phase_margin_deg": p.phase_margin,
             "continuous_max_real_1_s": float(np.max(p.continuous_poles.real))}
            for p in self.points
        ]


def stability_sweep(X_grid: Sequence[float] | None = None, gains: GainLaw | None = None,
                    config: PlantConfig | None = None, sensors: Sensors | None = None) -> StabilitySweep:
    """Analyse the loop at each contraction of ``X_grid`` [m] (default 1 mm … 0.3 L)."""
    xs = sweep_grid(X_grid)
    pts = tuple(analyze_point(x, gains, config, sensors) for x in xs)
    arr = lambda name: np.array([getattr(p, name) for p in pts])  # noqa: E731
    return StabilitySweep(xs, arr("stable"), arr("spectral_radius"), arr("wn"), arr("zeta"),
                          arr("gain_margin"), arr("phase_margin"), pts)


def lqr_schedule(X_grid: Sequence[float] | None = None, config: PlantConfig | None = None,
                 x_scale: Sequence[float] = (0.5, 50.0, 0.1e-3, 20e-3), u_scale: float = 5e-3,
                 period: float = CONTROL_PERIOD) -> ScheduledGains:
    """Discrete LQR gains (``ct.dlqr``) on the ZOH + delay model at each contraction.

    Bryson weights: Q = diag(1/x_scale²) on (θ [rad], ω [rad/s], X [m], V [m/s]), a small weight on
    the delay state, R = 1/u_scale² [1/(N·m)²]. The result feeds back (θ, ω, X, V, previous
    command); the firmware's filtered velocities stand in for ω, V (the sweep checks that loop).
    """
    cfg = config or PlantConfig()
    xs = sweep_grid(X_grid)
    Q = np.diag(list(1.0 / np.asarray(x_scale, dtype=float) ** 2) + [1.0 / (10 * u_scale) ** 2])
    R = np.array([[1.0 / u_scale**2]])
    K = []
    for x in xs:
        pd = discrete_plant(linearize_plant(x, cfg), period)
        k, _, _ = ct.dlqr(pd.A, pd.B, Q, R)
        K.append(np.asarray(k).ravel())
    return ScheduledGains(xs, np.array(K), f"dlqr x_scale={tuple(x_scale)} u_scale={u_scale}")


def linear_initial_response(X0: float, dX: float, samples: int, gains: GainLaw | None = None,
                            config: PlantConfig | None = None, sensors: Sensors | None = None,
                            period: float = CONTROL_PERIOD) -> np.ndarray:
    """Payload deviation X_k − X₀ [m], shape (samples,), of the linear digital loop after the
    payload starts displaced by ``dX`` [m] at rest (motor at θ₀, held torque at its rest value,
    the firmware's first reading already taken). The nonlinear counterpart is
    :func:`tsa_topp.analysis.testbed.simulate.track` with ``initial_state`` (the tests compare the two)."""
    cl = analyze_point(X0, gains, config, sensors, period).closed_loop
    est = (sensors or Sensors()).estimator
    x = np.zeros(cl.nstates)
    x[2] = dX      # plant X
    # the estimator as track() starts it, at rest at the displaced reading (after the 5 plant states)
    x[5:] = est.loop_initial(0.0, dX, period)
    out = np.empty(samples)
    for k in range(samples):
        out[k] = x[2]
        x = cl.A @ x
    return out


def gain_range(X0: float, gains: GainLaw | None = None, config: PlantConfig | None = None,
               sensors: Sensors | None = None, lo: float = 1e-3, hi: float = 1e3) -> tuple[float, float]:
    """Factors (k_min, k_max) around 1 between which k·gains keeps the digital loop stable.

    Found by bisection on the spectral radius, searched within [lo, hi]; (nan, nan) if the loop is
    unstable at k = 1. Complements ``ct.stability_margins``, whose single gain margin can be a
    lower (gain-reduction) margin for this conditionally stable loop.
    """
    base = gains or ReferenceGains(params=(config or PlantConfig()).params)
    scaled = lambda k: (lambda X: tuple(k * np.asarray(base(X))))  # noqa: E731
    def ok(k: float) -> bool:
        return _radius(X0, scaled(k), config, sensors) < 1.0

    if not ok(1.0):
        return float("nan"), float("nan")

    def edge(a: float, b: float) -> float:  # a stable, b unstable (or the search bound)
        if ok(b):
            return b
        for _ in range(30):
            m = np.sqrt(a * b)
            a, b = (m, b) if ok(m) else (a, m)
        return float(np.sqrt(a * b))

    return edge(1.0, lo), edge(1.0, hi)


def calibration_table(damping_ratios: Sequence[float] = (0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8),
                      estimators: dict[str, Estimator] | None = None,
                      X_grid: Sequence[float] | None = None, params: TSAParams | None = None) -> dict:
    """Worst spectral radius over the stroke of the reference loop, per (estimator, ζ_s) — F1 alone.

    With the default gain reading; a Kalman filter is designed with the row's ζ_s (as in the
    calibration). Also every reading of the gain units at the default damping and estimator. The
    full study (F1–F4 over every unknown) is :mod:`tsa_topp.analysis.testbed.calibration`.

    Returns
    -------
    dict with ``damping_ratios``, ``estimators`` (labels), ``worst_radius`` (list of rows, one per
    estimator) and ``units`` (reading -> worst radius).
    """
    from dataclasses import replace

    from .estimators import VelocityEstimator
    from .kalman import KalmanEstimator

    p = params or TSAParams()
    ests = estimators or {"raw difference": VelocityEstimator(), "lowpass1 300 Hz": VelocityEstimator("lowpass1", 300.0),
                          "Kalman filter (default)": Sensors().estimator}
    rows = []
    for est in ests.values():
        row = []
        for z in damping_ratios:
            e = replace(est, damping_ratio=z) if isinstance(est, KalmanEstimator) and est.damping_ratio is None else est
            row.append(worst_radius(ReferenceGains(params=p), PlantConfig(params=p, damping_ratio=z),
                                    Sensors(estimator=e), X_grid)[0])
        rows.append(row)
    units = {u: worst_radius(ReferenceGains(units=u, params=p), PlantConfig(params=p), Sensors(), X_grid)[0]
             for u in UNIT_READINGS}
    return {"damping_ratios": list(map(float, damping_ratios)), "estimators": list(ests),
            "worst_radius": rows, "units": units}
