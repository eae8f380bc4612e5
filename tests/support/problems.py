"""Problems shared by every test module: build transitions here, nowhere else."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tsa_topp import MIN_CONTRACTION, InfeasibleTransitionError, Limits, PlanInfo, TSAParams, Transition

REFERENCE = Limits()
TIGHT = Limits(max_torque=25e-3, max_speed=600.0, min_tension=8.0)
LOOSE = Limits(max_torque=45e-3, max_speed=1500.0, min_tension=2.0)
LIMIT_SETS = {"reference": REFERENCE, "tight": TIGHT, "loose": LOOSE}

#: The reference transition (docs/model.md §5.2) (5 mm -> 30 mm).
def reference_transition(limits: Limits = REFERENCE, params: TSAParams | None = None) -> Transition:
    return Transition(5e-3, 30e-3, params or TSAParams(), limits)


def spread_transitions(n: int, limits: Limits = REFERENCE, lo: float = 1e-3, hi: float = 45e-3,
                       seed: int = 0) -> list[Transition]:
    """``n`` transitions over [lo, hi] m, alternating up and down, with strokes from 1 mm up.

    Deterministic (seeded); ends the limits cannot hold at rest are skipped (the reference torque
    holds the payload up to ~49 mm, the tight one up to ~38 mm).
    """
    rng = np.random.default_rng(seed)
    out: list[Transition] = []
    while len(out) < n:
        a, b = np.sort(rng.uniform(lo, hi, 2))
        if b - a < 1e-3:
            continue
        up = len(out) % 2 == 0
        ends = (float(a), float(b)) if up else (float(b), float(a))
        try:
            out.append(Transition(*ends, TSAParams(), limits))
        except InfeasibleTransitionError:  # beyond the holding torque of tight limits
            continue
    return out


def grid_transitions(limits: Limits = REFERENCE) -> list[Transition]:
    """Pairs of the points 1, 5, 12, 20, 30, 40, 45 mm in both directions that are rest-feasible
    under ``limits`` (42 under the reference limits)."""
    pts = [1e-3, 5e-3, 12e-3, 20e-3, 30e-3, 40e-3, 45e-3]
    out = []
    for a in pts:
        for b in pts:
            if a != b:
                try:
                    out.append(Transition(a, b, TSAParams(), limits))
                except InfeasibleTransitionError:
                    pass
    return out


def min_jerk_trajectory(transition: Transition, duration: float):
    """Rest-to-rest quintic X = X_i + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = t/duration (one piece).

    Feasible when ``duration`` is long (slow-plan tracking); a short one asks for more than the
    limits (e.g. downward faster than gravity: negative tension, the slack test).
    """
    from tsa_topp import Trajectory

    d = duration
    c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * transition.delta
    c[-1] += transition.start
    return Trajectory(transition, [0.0, d], c[:, None], PlanInfo("min-jerk (test)"))


# --------------------------------------------------------------------------- random problem space
# One mapping from unit draws to a problem, driven by hypothesis in the suite and by a seeded numpy
# generator in the soak (tests/soak.py), so both explore exactly the same space.

#: Number of unit draws :func:`problem_from_unit` consumes.
N_DRAWS = 11

#: Bounds of the random limits: from tight-but-feasible to loose.
TORQUE_RANGE = (22e-3, 50e-3)     # N·m
SPEED_RANGE = (400.0, 2000.0)     # rad/s
TENSION_RANGE = (1.0, 12.0)       # N
PERTURBATION = 0.3                #: ± relative change of mass, L, r, K_r*, K_L*
SHORT_STROKE = 0.5e-3             #: "short" strokes are ≤ this [m]


@dataclass(frozen=True)
class Problem:
    """A generated planning problem, before the Transition checks it.

    ``build()`` gives the Transition or raises the typed error a user would get (an end the limits
    cannot hold at rest is an InfeasibleTransitionError, not a planner failure).
    """

    start: float
    goal: float
    params: TSAParams
    limits: Limits
    label: str

    def build(self) -> Transition:
        return Transition(self.start, self.goal, self.params, self.limits)


def _lerp(lo: float, hi: float, u: float) -> float:
    # clipped: lo + (hi − lo)·1 can round past hi (50.700000000000016 mm against 50.7 mm)
    return min(max(lo + (hi - lo) * u, min(lo, hi)), max(lo, hi))


def _log_lerp(lo: float, hi: float, u: float) -> float:
    return float(np.exp(_lerp(np.log(lo), np.log(hi), u)))


def problem_from_unit(u) -> Problem:
    """Map ``N_DRAWS`` numbers in [0, 1] to a problem.

    Ends: 20 % of starts within 1 mm of X = 0 (log-uniform down to MIN_CONTRACTION, where J → 0),
    20 % within 2 mm of the 0.3 L bound, the rest uniform; strokes: 30 % short (≤ 0.5 mm,
    log-uniform down to 1 µm), the rest uniform over the range; up or down with equal odds (the
    other way when the range ends); limits uniform over the ranges above; in half of the problems
    mass, L, r and the two stiffnesses are each scaled by a factor in [0.7, 1.3].
    """
    u = [min(max(float(v), 0.0), 1.0) for v in u]
    if len(u) != N_DRAWS:
        raise ValueError(f"problem_from_unit needs {N_DRAWS} draws, got {len(u)}")
    nominal = TSAParams()
    if u[6] < 0.5:
        params, tag = nominal, "nominal"
    else:
        f = [1.0 + PERTURBATION * (2.0 * v - 1.0) for v in u[7:11]]
        params = replace(nominal, mass=nominal.mass * f[0], length=nominal.length * f[1],
                         radius=nominal.radius * f[2], k_radial=nominal.k_radial * f[3],
                         k_axial=nominal.k_axial * f[3])
        tag = "perturbed"
    lo, hi = MIN_CONTRACTION, params.max_contraction
    if u[0] < 0.2:
        start, where = _log_lerp(lo, 1e-3, u[0] / 0.2), "near 0"
    elif u[0] > 0.8:
        start, where = _lerp(hi - 2e-3, hi, (u[0] - 0.8) / 0.2), "near 0.3 L"
    else:
        start, where = _lerp(lo, hi, (u[0] - 0.2) / 0.6), "mid"
    up = u[2] < 0.5
    room = hi - start if up else start - lo
    if room < 1e-6:
        up, room = not up, (hi - start if not up else start - lo)
    if u[1] < 0.3:
        stroke, length = min(_log_lerp(1e-6, SHORT_STROKE, u[1] / 0.3), room), "short"
    else:
        stroke, length = _lerp(1e-6, room, (u[1] - 0.3) / 0.7), "long"
    goal = min(max(start + (stroke if up else -stroke), lo), hi)
    limits = Limits(max_torque=_lerp(*TORQUE_RANGE, u[3]), max_speed=_lerp(*SPEED_RANGE, u[4]),
                    min_tension=_lerp(*TENSION_RANGE, u[5]))
    label = f"{where}, {length} {'up' if up else 'down'}, {tag} params"
    return Problem(float(start), float(goal), params, limits, label)


def problem_strategy():
    """Hypothesis strategy of :class:`Problem` (the same space as the soak)."""
    from hypothesis import strategies as st

    return st.lists(st.floats(0.0, 1.0), min_size=N_DRAWS, max_size=N_DRAWS).map(problem_from_unit)


def random_problems(n: int, seed: int = 0) -> list[Problem]:
    """``n`` problems from a seeded generator (the soak's driver)."""
    rng = np.random.default_rng(seed)
    return [problem_from_unit(rng.uniform(size=N_DRAWS)) for _ in range(n)]


def refused_problem_from_unit(u) -> Problem:
    """Map ``N_DRAWS`` numbers in [0, 1] to a move every planner must refuse.

    A downward move whose tension floor T_min is the resting tension m g − F_c (the friction sign
    of a release) of the drawn device: both ends hold at rest, but the payload cannot accelerate
    down without the tension dropping below T_min, so no motion exists. The ends, torque and speed
    limits and the device (half of the problems perturbed) are drawn as in
    :func:`problem_from_unit`; the torque limit is raised to hold the drawn ends.
    """
    base = problem_from_unit(u)
    p = base.params
    hi, lo = max(base.start, base.goal), min(base.start, base.goal)
    # the resting tension as Transition checks it (same expression, same rounding), so T_min = it exactly
    from tsa_topp import model

    resting = float(model.tension(p, hi, 0.0, 0.0, -1.0))
    holding = float(model.motor_torque(p, hi, 0.0, 0.0, -1.0))
    limits = Limits(max_torque=max(base.limits.max_torque, 1.05 * holding), max_speed=base.limits.max_speed,
                    min_tension=resting)
    label = f"down {hi * 1e3:.4g} -> {lo * 1e3:.4g} mm at T_min = the resting tension, {base.label.split(', ')[-1]}"
    return Problem(float(hi), float(lo), p, limits, label)


def refused_problem_strategy():
    """Hypothesis strategy of moves no planner can plan (:func:`refused_problem_from_unit`)."""
    from hypothesis import strategies as st

    return st.lists(st.floats(0.0, 1.0), min_size=N_DRAWS, max_size=N_DRAWS).map(refused_problem_from_unit)


#: Fixed cases every planner must handle: (start, goal) [m] under the reference device and limits.
REFERENCE_CASES = {
    "reference 5 -> 30 mm": (5e-3, 30e-3),
    "reference 30 -> 5 mm": (30e-3, 5e-3),
    "from the lowest end": (MIN_CONTRACTION, 10e-3),
    "to the lowest end": (10e-3, MIN_CONTRACTION),
    "1 µm near 0": (MIN_CONTRACTION, MIN_CONTRACTION + 1e-6),
    "0.5 mm mid-stroke": (20e-3, 20.5e-3),
    "full holdable stroke up": (1e-3, 48e-3),
    "from 0.3 L down": (0.3 * 0.169, 40e-3),
}


def reference_cases() -> dict[str, Transition]:
    return {name: Transition(a, b) for name, (a, b) in REFERENCE_CASES.items()}


#: Moves the soak found refused although the exact model admits them (seed 2026 unless noted; index),
#: kept as regression cases: (start [m], goal [m], Limits), reference device.
SOAK_FOUND = {
    "toppra rows empty the end split (#191)": (0.02932370798925312, 0.029322534735005946,
                                              Limits(0.028762518651209032, 1317.5861423922593, 8.406248222235462)),
    "toppra rows empty the end split (#1727)": (0.04942317856176317, 0.049424350679787406,
                                               Limits(0.03791357152812868, 1061.2628724706578, 1.7806362953945816)),
    "ruckig box closes below the first speed node (#1765)": (0.012464076177603664, 0.04224188818735853,
                                                             Limits(0.027585554395435696, 859.1816087475328,
                                                                    3.2160518587454994)),
    # holding torque at the start is 0.9967 τ_n: the back-off margin 0.0074 used to make the NLP infeasible
    "ocp-jerk margin at a rest end near the holding limit (#631)": (0.05041235750733143, 0.00022283268949824936,
                                                                    Limits(0.022881200264998743, 1101.444789662116,
                                                                           11.12177934328644)),
    # seed 7: ruckig rejects one of the 74 candidate boxes (ErrorInvalidInput, step 1) of a 4 µm move
    "ruckig rejects one candidate box (seed 7, #1538)": (0.0003870940647210016, 0.0003915388215894261,
                                                         Limits(0.049207147400772706, 731.7679674807221,
                                                                3.2536765388633655)),
}


def soak_found(name: str) -> Transition:
    start, goal, limits = SOAK_FOUND[name]
    return Transition(start, goal, TSAParams(), limits)


# --------------------------------------------------------------------------- the antagonistic pair
# One mapping from unit draws to a pair problem, driven by hypothesis in the suite and by a seeded
# numpy generator in the soak (tests/support/soak.py --device pair), as for the single device.

def pair_transition(start_deg: float, goal_deg: float, params=None, limits=None):
    """A pair move between joint angles given in degrees (reference pair and limits by default)."""
    import math

    from tsa_topp.pair import PairLimits, PairParams, PairTransition

    return PairTransition(math.radians(start_deg), math.radians(goal_deg), params or PairParams(),
                          limits or PairLimits())


def reference_pair_transitions():
    """The reference moves of docs/model.md §6.3: −45° → +45° and back."""
    return [pair_transition(-45.0, 45.0), pair_transition(45.0, -45.0)]


#: Number of unit draws :func:`pair_problem_from_unit` consumes.
N_PAIR_DRAWS = 14
PULLEY_RANGE = (8e-3, 20e-3)        # ρ [m]
REST_RANGE = (8e-3, 30e-3)          # X⁰ [m]
GRAVITY_FACTORS = (0.3, 1.5)        # G₀ / (m g ρ) when gravity is on
MAX_TENSION_RANGE = (30.0, 80.0)    # T_max [N] when set
SHORT_ANGLE = 0.01                  #: "short" moves are ≤ this [rad]


@dataclass(frozen=True)
class PairProblem:
    """A generated pair planning problem; ``build()`` gives the PairTransition or the typed error a
    user would get (an end the limits cannot hold at rest is an InfeasibleTransitionError)."""

    start: float
    goal: float
    params: object
    limits: object
    label: str

    def build(self):
        from tsa_topp.pair import PairTransition

        return PairTransition(self.start, self.goal, self.params, self.limits)


def pair_problem_from_unit(u):
    """Map ``N_PAIR_DRAWS`` numbers in [0, 1] to a pair problem.

    Pulley radius and X⁰ uniform over their ranges, the joint's inertia and friction the reference
    payload reflected through that pulley; gravity off in half of the problems, else G₀ = f m g ρ;
    in half of them string 2 differs from string 1 (L, r, motor inertia each scaled in [0.7, 1.3]);
    T_max set in a fifth; limits as the single device's space. Ends: 20 % within 2 % of an end of
    the admissible range (where a string is nearly released or the joint range ends), strokes 30 %
    short (log-uniform from 1e-5 rad), up or down with equal odds.
    """
    from tsa_topp.pair import PairLimits, PairParams

    u = [min(max(float(v), 0.0), 1.0) for v in u]
    if len(u) != N_PAIR_DRAWS:
        raise ValueError(f"pair_problem_from_unit needs {N_PAIR_DRAWS} draws, got {len(u)}")
    ref = TSAParams()
    rho, x0 = _lerp(*PULLEY_RANGE, u[6]), _lerp(*REST_RANGE, u[7])
    tags = []
    gravity = 0.0
    if u[8] >= 0.5:
        gravity = _lerp(*GRAVITY_FACTORS, (u[8] - 0.5) / 0.5) * ref.mass * ref.gravity * rho
        tags.append("gravity")
    else:
        tags.append("no gravity")
    tsa_2 = ref
    if u[9] >= 0.5:
        f = [1.0 + PERTURBATION * (2.0 * v - 1.0) for v in u[11:14]]
        tsa_2 = replace(ref, length=ref.length * f[0], radius=ref.radius * f[1], inertia=ref.inertia * f[2])
        tags.append("different strings")
    params = PairParams(ref, tsa_2, rho, x0, ref.mass * rho**2, ref.payload_viscous * rho**2,
                        ref.payload_coulomb * rho, gravity)
    t_max = math.inf
    if u[10] >= 0.8:
        t_max = _lerp(*MAX_TENSION_RANGE, (u[10] - 0.8) / 0.2)
        tags.append("T_max")
    side = Limits(max_torque=_lerp(*TORQUE_RANGE, u[3]), max_speed=_lerp(*SPEED_RANGE, u[4]),
                  min_tension=_lerp(*TENSION_RANGE, u[5]))
    limits = PairLimits.both(side, t_max)
    lo, hi = params.angle_range
    span = hi - lo
    if u[0] < 0.1:
        start, where = lo + 0.02 * span * u[0] / 0.1, "near the low end"
    elif u[0] > 0.9:
        start, where = hi - 0.02 * span * (u[0] - 0.9) / 0.1, "near the high end"
    else:
        start, where = _lerp(lo, hi, (u[0] - 0.1) / 0.8), "mid"
    up = u[2] < 0.5
    room = hi - start if up else start - lo
    if room < 1e-5:
        up, room = not up, (start - lo if up else hi - start)
    if u[1] < 0.3:
        stroke, length = min(_log_lerp(1e-5, SHORT_ANGLE, u[1] / 0.3), room), "short"
    else:
        stroke, length = _lerp(1e-5, room, (u[1] - 0.3) / 0.7), "long"
    goal = min(max(start + (stroke if up else -stroke), lo), hi)
    label = f"{where}, {length} {'up' if up else 'down'}, {', '.join(tags)}"
    return PairProblem(float(start), float(goal), params, limits, label)


def pair_problem_strategy():
    """Hypothesis strategy of :class:`PairProblem` (the same space as the pair soak)."""
    from hypothesis import strategies as st

    return st.lists(st.floats(0.0, 1.0), min_size=N_PAIR_DRAWS, max_size=N_PAIR_DRAWS).map(pair_problem_from_unit)


def random_pair_problems(n: int, seed: int = 0) -> list:
    """``n`` pair problems from a seeded generator (the pair soak's driver)."""
    rng = np.random.default_rng(seed)
    return [pair_problem_from_unit(rng.uniform(size=N_PAIR_DRAWS)) for _ in range(n)]


def pair_reference_cases() -> dict:
    """Fixed moves every pair planner must plan (reference pair and limits unless named)."""
    from tsa_topp.pair import PairLimits, PairParams

    diff = PairParams(tsa_2=replace(TSAParams(), length=0.14, radius=0.6e-3, inertia=25e-7))
    return {
        "reference -45° -> +45°": pair_transition(-45.0, 45.0),
        "reference +45° -> -45°": pair_transition(45.0, -45.0),
        "no gravity -45° -> +45°": pair_transition(-45.0, 45.0, PairParams(gravity_torque=0.0)),
        "1° at 10°": pair_transition(10.0, 11.0),
        "0.001 rad near 0": pair_transition(0.0, math.degrees(1e-3)),
        "whole range down": pair_transition(math.degrees(1.0), math.degrees(-1.0)),
        "different strings -30° -> +50°": pair_transition(-30.0, 50.0, diff),
        "T_max 40 N": pair_transition(-45.0, 45.0, limits=PairLimits.both(Limits(), 40.0)),
    }


#: Near the edges (the issue's bars): each planner plans or refuses naming the binding limit.
def pair_edge_cases() -> dict:
    from tsa_topp.pair import PairParams

    return {
        # holding torque_1 at 0.8 rad is 34.6 mN·m of 35 (measured; G₀ = 0.52 N·m cannot be held)
        "heavy gravity, holding torque near the limit": pair_transition(0.0, math.degrees(0.8),
                                                                         PairParams(gravity_torque=0.51)),
        # X₂ = 12.6 mm − 12.5 mm = 0.1 mm at the goal: string 2 almost fully released
        "string 2 almost fully released": pair_transition(0.0, math.degrees(1.0), PairParams(rest_contraction=12.6e-3)),
    }


# --------------------------------------------------------------------------- the spring-return joint
# Random devices of tsa_topp.devices.spring_return, each planned as its equivalent single TSA (the
# soak's --device spring-return and tests/tsa_topp/devices/test_spring_return.py).

#: Number of unit draws :func:`spring_problem_from_unit` consumes.
N_SPRING_DRAWS = 11
SPRING_PULLEY_RANGE = (6e-3, 20e-3)  # ρ [m]
RATE_RANGE = (0.03, 0.3)             # k_s [N·m/rad], log-uniform
PRELOAD_RANGE = (0.2, 2.5)           # −q₀ [rad]: the spring's free angle below q = 0
ZERO_RANGE = (2e-3, 25e-3)           # X⁰ [m]
INERTIA_RANGE = (0.5e-4, 8e-4)       # I_q [kg·m²], log-uniform


@dataclass(frozen=True)
class SpringProblem:
    """A random spring-return move; ``build()`` gives its single-TSA Transition or the typed error."""

    start: float     # joint angles [rad]
    goal: float
    params: object
    limits: Limits
    label: str

    def build(self) -> Transition:
        from tsa_topp.devices import SpringReturnTransition

        return SpringReturnTransition(self.start, self.goal, self.params, self.limits).transition


def spring_problem_from_unit(u) -> SpringProblem:
    """Map ``N_SPRING_DRAWS`` numbers in [0, 1] to a problem: the device, the limits (the ranges
    of the single device's space) and two ends: in 85 % uniform over the angles where the spring
    alone holds T_min (q ≥ q₀ + ρ T_min / k_s; friction or the torque bound may still refuse one),
    in 15 % over the whole range (refusals at rest: a spring too weak there)."""
    from tsa_topp.devices import SpringReturnParams

    u = [min(max(float(v), 0.0), 1.0) for v in u]
    rho = SPRING_PULLEY_RANGE[0] + (SPRING_PULLEY_RANGE[1] - SPRING_PULLEY_RANGE[0]) * u[0]
    k_s = math.exp(math.log(RATE_RANGE[0]) + (math.log(RATE_RANGE[1]) - math.log(RATE_RANGE[0])) * u[1])
    q0 = -(PRELOAD_RANGE[0] + (PRELOAD_RANGE[1] - PRELOAD_RANGE[0]) * u[2])
    log_i = np.log(INERTIA_RANGE)
    sp = SpringReturnParams(pulley_radius=rho, spring_rate=k_s, spring_free_angle=q0,
                            contraction_at_zero=ZERO_RANGE[0] + (ZERO_RANGE[1] - ZERO_RANGE[0]) * u[3],
                            joint_inertia=math.exp(log_i[0] + (log_i[1] - log_i[0]) * u[4]))
    limits = Limits(max_torque=TORQUE_RANGE[0] + (TORQUE_RANGE[1] - TORQUE_RANGE[0]) * u[5],
                    max_speed=SPEED_RANGE[0] + (SPEED_RANGE[1] - SPEED_RANGE[0]) * u[6],
                    min_tension=TENSION_RANGE[0] + (TENSION_RANGE[1] - TENSION_RANGE[0]) * u[7])
    lo, hi = sp.angle_range
    held = q0 + rho * limits.min_tension / k_s
    if u[10] < 0.85 and held < hi:
        lo = max(lo, held)
    start, goal = lo + (hi - lo) * u[8], lo + (hi - lo) * u[9]
    label = (f"rho {rho * 1e3:.3g} mm, k_s {k_s:.3g} N·m/rad, q0 {math.degrees(q0):.4g} deg, "
             f"{'up' if goal > start else 'down'}")
    return SpringProblem(float(start), float(goal), sp, limits, label)


def random_spring_problems(n: int, seed: int = 0) -> list[SpringProblem]:
    """``n`` spring-return problems from a seeded generator (the soak's driver)."""
    rng = np.random.default_rng(seed)
    return [spring_problem_from_unit(rng.uniform(size=N_SPRING_DRAWS)) for _ in range(n)]
