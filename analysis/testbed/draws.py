r"""Realizations: what differs between two runs of the same rig, and every tracked number as a spread.

A tracked run is one draw of what no rig controls (docs/testbed.md §4.1):

- **sensor noise** — Gaussian position noise before the floor quantization of every encoder, with a
  standard deviation of :attr:`Draws.encoder_noise` counts (0.5 by default: a reading that flickers by
  a count, as a real encoder on a vibrating rig does), seeded per draw;
- **a start offset** — the payload starts at rest up to :attr:`Draws.start_offset` from the start
  of the first move (±18 µm, one count: inside the smallest settling band, so within any previous
  move's band; the pair's joint by that much of string, ±18 µm / ρ, one joint count);
- **last-bit differences** — every feedback gain and the feedforward τ* multiplied by 1 + ε with
  ε ~ N(0, :attr:`Draws.jitter`) (1e-9: what another BLAS kernel or compiler changes).

Draw d of seed s uses the streams ``SeedSequence([s, d])`` (noise) and ``SeedSequence([s, d, 1])``
(offset and jitter), whatever else runs beside it: the same draw of every planner sees the same
noise (common random numbers), and a result does not depend on how draws are batched. The draws of
all planners run side by side in the compiled loop (:func:`~.simulate.track_lanes`).

Every tracked number is then reported per draw and summarized by :func:`spread` (median and the
p5–p95 interval); a move that did not settle is censored at its record length
(:attr:`~.metrics.TrackingMetrics.settling_bound_s`), never dropped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from tsa_topp import InvalidParameterError
from tsa_topp.checks import require_number

from . import DEFAULT_DRAWS
from .plant import SimulationError
from .controller import DEFAULT_UNITS, ReferenceGains
from .pair_simulate import PAIR  # noqa: F401 - registers the pair's plans (simulate.DEVICES)
from .simulate import DEFAULT_HOLD, Lane, device_of, track_lanes

__all__ = ["Draws", "DEFAULT_DRAWS", "Spread", "spread", "track_draws", "track_chains", "chain_holds",
           "track_pair_sequence"]


@dataclass(frozen=True)
class Draws:
    """How many realizations, from which seed, and how large what differs between them is.

    Parameters
    ----------
    count : int — number of draws R (≥ 1)
    seed : int — the seed of draw 0 … R − 1 (≥ 0)
    encoder_noise : float — std of the position noise before quantization [counts of each encoder]
    start_offset : float — half-width of the uniform start offset of the first move [m]
    jitter : float — relative std of the factor on the feedback gains and on τ* [-]
    """

    count: int = DEFAULT_DRAWS
    seed: int = 0
    encoder_noise: float = 0.5
    start_offset: float = 18e-6
    jitter: float = 1e-9

    def __post_init__(self) -> None:
        if not (isinstance(self.count, (int, np.integer)) and not isinstance(self.count, bool) and self.count >= 1):
            raise InvalidParameterError(f"realizations = {self.count!r}; must be an integer >= 1")
        if not (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool) and self.seed >= 0):
            raise InvalidParameterError(f"seed = {self.seed!r}; must be an integer >= 0")
        require_number("Draws.encoder_noise", self.encoder_noise, 0.0, unit="counts")
        require_number("Draws.start_offset", self.start_offset, 0.0, unit="m")
        require_number("Draws.jitter", self.jitter, 0.0)

    @classmethod
    def nominal(cls) -> "Draws":
        """One draw with nothing drawn: no noise, no offset, no jitter (the run before realizations)."""
        return cls(1, 0, 0.0, 0.0, 0.0)

    def sensors(self, base: Any) -> Any:
        """``base`` (any device's sensors) with this noise level (the generator is per draw, :meth:`streams`)."""
        return base.noisy(self.encoder_noise)

    def streams(self, d: int) -> tuple[np.random.Generator, float, float, float]:
        """Draw d: (noise generator, start offset [m], gain factor, feedforward factor)."""
        noise = np.random.default_rng(np.random.SeedSequence([int(self.seed), int(d)]))
        other = np.random.default_rng(np.random.SeedSequence([int(self.seed), int(d), 1]))
        offset, eg, ef = other.uniform(-1.0, 1.0), other.normal(), other.normal()
        return noise, self.start_offset * offset, 1.0 + self.jitter * eg, 1.0 + self.jitter * ef


@dataclass(frozen=True)
class Spread:
    """A tracked quantity over the draws: median and the p5–p95 interval, with the counts.

    ``censored`` counts draws whose value is a bound (a settling time at least its record, a κ_t
    bound); ``undefined`` those without a value at all. Non-finite values are not in the quantiles.
    """

    median: float
    low: float
    high: float
    count: int
    censored: int = 0
    undefined: int = 0

    def as_dict(self) -> dict[str, Any]:
        f = (lambda v: v if math.isfinite(v) else None)
        return {"median": f(self.median), "low": f(self.low), "high": f(self.high), "count": self.count,
                "censored": self.censored, "undefined": self.undefined}

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high

    def text(self, fmt: str = ".4g") -> str:
        """'median [low–high]' (with '≥'/'≤' marks where censored draws are in)."""
        if not math.isfinite(self.median):
            return "n/a"
        return f"{self.median:{fmt}} [{self.low:{fmt}}–{self.high:{fmt}}]"


def spread(values: Sequence[float], censored: int = 0, low: float = 5.0, high: float = 95.0) -> Spread:
    """:class:`Spread` of ``values`` (the p``low``–p``high`` interval, linear interpolation)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    fin = v[np.isfinite(v)]
    undefined = len(values) - fin.size
    if fin.size == 0:
        return Spread(math.nan, math.nan, math.nan, len(values), censored, undefined)
    lo, med, hi = np.percentile(fin, [low, 50.0, high])
    return Spread(float(med), float(lo), float(hi), len(values), censored, undefined)


def chain_holds(trajectories: Sequence[Any], holds: float | Sequence[float]) -> list[float]:
    """The hold after each plan of one chain [s] (one value for all, or one per plan).

    Raises InvalidParameterError for an empty chain or a ``holds`` of the wrong length."""
    if not trajectories:
        raise InvalidParameterError("a chained run needs at least one trajectory")
    hs = [float(holds)] * len(trajectories) if np.ndim(holds) == 0 else [float(h) for h in holds]
    if len(hs) != len(trajectories):
        raise InvalidParameterError(f"holds has {len(hs)} values for {len(trajectories)} trajectories")
    return hs


def track_draws(trajectory: Any, draws: Draws | None = None, hold: float = DEFAULT_HOLD,
                plant: Any = None, sensors: Any = None, **options: Any) -> list[Any]:
    """One plan (of any device) tracked over the draws (one lane each, side by side); see :func:`track_chains`.

    Raises SimulationError where the plant left its valid range in a draw."""
    runs = track_chains({"plan": [trajectory]}, {"plan": [hold]}, draws, plant=plant, sensors=sensors, **options)
    out = []
    for chain in runs["plan"]:
        if isinstance(chain[0], SimulationError):
            raise chain[0]
        out.append(chain[0])
    return out


def track_chains(plans: dict[str, Sequence[Any]], holds: dict[str, Sequence[float | None]],
                 draws: Draws | None = None, plant: Any = None, sensors: Any = None,
                 plants: dict[str, Any] | None = None, **options: Any) -> dict[str, list[list[Any]]]:
    """Every named chain of plans tracked as one continuous run per draw, all draws side by side.

    Move i + 1 of a chain starts from move i's final state, with its last command held and the
    firmware's estimator running on, so nothing is reset between moves: an overshoot, a stretched
    string or a load held off target by stiction is where the next move begins. The plans are of
    one device (the single TSA's Trajectory, the pair's PairTrajectory: :func:`~.simulate.device_of`).

    Parameters
    ----------
    plans : name -> one plan (or None) per move; each chain's moves follow on one another
    holds : name -> the time simulated after each plan [s] (as :func:`~.chains.record_holds`)
    draws : Draws, optional — the realizations (default :class:`Draws` ())
    plant : optional — the rig's plant (default: the identified one of the first plan)
    sensors : optional — the encoders and estimator (their noise is the draws')
    plants : optional — a plant per name instead of ``plant`` (model-error plants)
    **options — of :func:`~.simulate.track_lanes` (gains, period, band, …)

    Returns
    -------
    name -> per draw, per move: the device's tracking record; the SimulationError of the move where
    the plant left its valid range (the chain of that draw stops there: None after it); None where
    the plan is None (a chain restarts from rest at the next move that has a plan).

    Raises
    ------
    InvalidParameterError — chains of different lengths, or a plan that does not start where the
        previous one of its chain ends (more than 1e-6 apart, in m or rad).
    """
    dr = draws or Draws()
    names = list(plans)
    moves = {len(v) for v in plans.values()}
    if len(moves) != 1:
        raise InvalidParameterError("every chain needs the same number of moves")
    nmoves = moves.pop()
    first = next((t for v in plans.values() for t in v if t is not None), None)
    if first is None:
        return {n: [[None] * nmoves for _ in range(dr.count)] for n in names}
    dev = device_of(first)
    for n in names:
        for i in range(1, nmoves):
            a, b = plans[n][i - 1], plans[n][i]
            if a is not None and b is not None and abs(a.transition.goal - b.transition.start) > 1e-6:
                raise InvalidParameterError(
                    f"trajectory {i + 1} starts at {dev.position_text(b.transition.start)} but trajectory {i} ends at "
                    f"{dev.position_text(a.transition.goal)} (chain {n!r})")
    sens = dr.sensors(sensors or dev.default_sensors())
    # each (name, draw) lane its own generators: the same draw of every chain sees the same noise
    streams = {n: [dr.streams(d) for d in range(dr.count)] for n in names}
    out: dict[str, list[list[Any]]] = {n: [[None] * nmoves for _ in range(dr.count)] for n in names}
    # the carried state of each (name, draw) lane: (plant state, last command, estimator) or None
    carry: dict[tuple[str, int], Any] = {}
    broken: set[tuple[str, int]] = set()
    for i in range(nmoves):
        lanes, keys = [], []
        for n in names:
            traj = plans[n][i]
            if traj is None:
                for d in range(dr.count):
                    carry.pop((n, d), None)
                continue
            cfg = (plants or {}).get(n) or plant or dev.default_plant(traj)
            for d in range(dr.count):
                if (n, d) in broken:
                    continue
                rng, offset, gf, ff = streams[n][d]
                c = carry.get((n, d)) or (dev.rest_state(cfg, traj, offset), None, None)
                lanes.append(Lane(traj, float(holds[n][i]), cfg, sens, c[0], c[1], c[2], rng, gf, ff))
                keys.append((n, d))
        for (n, d), res in zip(keys, track_lanes(lanes, **options)):
            out[n][d][i] = res
            if isinstance(res, SimulationError):
                broken.add((n, d))
                carry.pop((n, d), None)
            else:
                carry[(n, d)] = (res.final_state, res.final_command, res.final_estimate)
    return out


def track_pair_sequence(trajectories: Sequence[Any], holds: float | Sequence[float] = DEFAULT_HOLD,
                        plant: Any = None, sensors: Any = None,
                        units: str = DEFAULT_UNITS, **options: Any) -> list[Any]:
    """Track a chain of pair plans as one continuous run: one nominal draw (no noise, offset or jitter) of
    :func:`~.draws.track_chains` (state, last commands and the filter carried on).

    Raises
    ------
    InvalidParameterError — an empty sequence, ``holds`` of the wrong length, or a plan that does not
        start where the previous one ends (more than 1 µrad apart).
    SimulationError — the plant left its valid range.
    """
    trajs = list(trajectories)
    runs = track_chains({"pair": trajs}, {"pair": chain_holds(trajs, holds)}, Draws.nominal(), plant=plant,
                        sensors=sensors, gains=ReferenceGains(units=units), **options)["pair"][0]
    for r in runs:
        if isinstance(r, SimulationError):
            raise r
    return runs
