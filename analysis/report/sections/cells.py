"""The cells and phrases every section prints: a number in display units, a tracked number as its
median over the draws with its p5–p95 interval, what the marks and n/a in a tracked cell mean.

Every number comes from ``results.json``: :func:`fmt` only scales units and rounds.
"""
from __future__ import annotations

import math
from typing import Any

__all__ = ["fmt", "spread_text", "kappa_t_text", "over", "MARKS", "NA_TRACKED", "draws_text", "tracking_mode",
           "unsettled", "not_settled", "row_cell", "fraction", "kinds", "word", "loop_cell", "rig_text", "value_text",
           "settings_text", "early_settling"]


def fmt(value: Any, scale: float = 1.0) -> str:
    """A table cell: four significant digits of value × scale, ``n/a`` for a missing value."""
    if value is None or isinstance(value, str):
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    v = float(value) * scale
    return f"{v:.4g}" if math.isfinite(v) else "n/a"



# --- tracked numbers over the draws ----------------------------------------------------------------
def spread_text(value: Any, interval: Any = None, scale: float = 1.0, bounds: Any = None, sign: str = "") -> str:
    """A tracked number as 'median [p5–p95]' in display units.

    ``bounds`` (three booleans: p5, median, p95) puts '≥' before a quantile that reads a draw whose
    move did not settle (its settling time is censored at the record: at least that); ``sign`` goes
    before all three (κ_t bounds: '≥' lower, '≤' upper). 'n/a' without a value."""
    if value is None or isinstance(value, str):
        return "n/a"
    b = list(bounds or (False, False, False))

    def one(v: Any, i: int) -> str:
        return ("≥" if b[i] else sign) + fmt(v, scale)

    text = one(value, 1)
    if interval and interval[0] is not None and interval[1] is not None:
        text += f" [{one(interval[0], 0)}–{one(interval[1], 2)}]"
    return text


_KAPPA_SIGN = {"exact": "", "lower": "≥", "upper": "≤"}


def kappa_t_text(entry: dict[str, Any] | None) -> str:
    """Tracked κ_t of a κ entry: its median and interval over the draws, '≥' / '≤' where the draws'
    values are bounds one way (``kappa_t_kind``), 'n/a' where they bound nothing ("mixed")."""
    e = entry or {}
    kind = e.get("kappa_t_kind")
    if e.get("kappa_t_tracked") is None or kind not in _KAPPA_SIGN:
        return "n/a"
    return spread_text(e["kappa_t_tracked"], e.get("kappa_t_interval"), sign=_KAPPA_SIGN[kind])


def over(res: dict[str, Any]) -> str:
    """How every spread reads: 'median [p5–p95] over R draws (seed s)'."""
    d = res["meta"].get("draws") or {}
    return f"median [p5–p95] over {d.get('count')} draws (seed {d.get('seed')})"


#: What the marks in a tracked cell mean (printed where they can appear).
MARKS = ("≥: a lower bound — the quantile reads a draw whose move did not settle within its record (its "
         "settling time is at least the record), or κ_t over draws on which only bang-bang moves did not settle "
         "(≤: only the smooth planner's)")
#: Why a tracked cell can be n/a.
NA_TRACKED = ("n/a: no tracked value — where the plant left its valid range the row's values are the plan's and "
              "it has no actual t_f, overshoot or slack; κ_t is n/a where the draws' values bound nothing (a draw "
              "on which moves of both planners did not settle, or bounds both ways)")


def draws_text(res: dict[str, Any]) -> str:
    d = res["meta"].get("draws") or {}
    if not d:
        return ""
    return (f"Each tracked number is its {over(res)}: R = {d['count']} realizations of what no rig controls "
            f"(sensor noise of {fmt(d['encoder_noise'])} counts on both encoders, a start offset within "
            f"±{fmt(d['start_offset'], 1e6)} µm, last-bit jitter {fmt(d['jitter'])} on the gains and τ*; "
            "tsa_topp.analysis.testbed.draws), the same draws for every planner.")


def tracking_mode(res: dict[str, Any]) -> str:
    """How the sequence was tracked and how long each record is."""
    return ("Each planner's sequence is tracked as one continuous run per draw (tsa_topp.analysis.testbed.draws."
            "track_chains): a move starts where the plant ended the previous one, nothing is reset; a move the "
            "planner failed on breaks the chain, which restarts from rest. Move i's record lasts the slowest plan "
            f"of that move plus {fmt(res['meta']['hold_s'])} s, the same for every planner (so RMS power and "
            f"∫|τ θ̇| dt are over the same window). {draws_text(res)}")


def unsettled(row: dict[str, Any]) -> str:
    """' (k/R not settled)' for a tracked record with draws that did not settle, else ''."""
    if row.get("settled", True) or "draws" not in row:
        return ""
    return f" ({row['draws'] - row['settled_draws']}/{row['draws']} not settled)"


def not_settled(table: dict[str, Any]) -> list[str]:
    """The longest-move rows (``table``: one controller's) with draws that did not settle, with how
    those records end."""
    out = []
    for name, r in table.items():
        if r.get("source") == "tracked" and not r.get("settled", True):
            k, R = r["draws"] - r["settled_draws"], r["draws"]
            how = ("every one at rest outside the band (held by friction: a longer record does not settle it)"
                   if r["stuck"] else f"{r['stuck_draws']} of them at rest outside the band, the others still moving")
            out.append(f"{name}: not settled on {k} of {R} draws, {how}; actual t_f counts them at the record's "
                       f"length (censored); median end error {fmt(r['end_error_m'], 1e6)} µm, band {fmt(r['band_m'], 1e6)} µm")
    return out



def row_cell(row: dict[str, Any], key: str, scale: float) -> str:
    """A longest-move table cell: the plan's or a tracked spread (with censored marks on actual t_f)."""
    spread = (row.get("spread") or {}).get(key)
    if spread is None:
        return fmt(row.get(key), scale)
    bounds = row.get("settling_bounds") if key == "tf_actual_s" else None
    return spread_text(row.get(key), spread, scale, bounds) + (unsettled(row) if key == "tf_actual_s" else "")



def fraction(k: Any, n: Any) -> str:
    return "n/a" if k is None or not n else f"{k}/{n}"


def kinds(k: dict[str, int] | None) -> str:
    return "n/a" if not k else "/".join(str(k.get(c, 0)) for c in ("exact", "lower", "upper", "undefined"))



def word(better: bool) -> str:
    return "yes" if better else "no"



def loop_cell(loop: dict[str, Any] | None, key: str, scale: float) -> str:
    if not loop:
        return "n/a"
    bounds = loop.get("settling_bounds") if key == "settling_time_s" else None
    return spread_text(loop.get(key), loop["spread"].get(key), scale, bounds)



def rig_text(rig: dict[str, Any]) -> str:
    if not rig:
        return "n/a"
    return (f"gain reading {rig['units']}, {rig['estimator']}, string damping ζ_s = {fmt(rig['damping_ratio'])}, "
            f"stiffness ×{fmt(rig['stiffness_scale'])}, Coulomb friction ×{fmt(rig['coulomb_scale'])}, stiction "
            f"ratio {fmt(rig['stiction_ratio'])}, reaction torque from the {rig['reaction']}")


#: How the rig's unknowns read in prose (results.json keys of a rig or a calibration configuration).
_SETTING_LABELS = {"units": "gain reading", "estimator": "estimator", "damping_ratio": "string damping ζ_s",
                   "stiffness_scale": "stiffness scale", "coulomb_scale": "Coulomb friction scale",
                   "stiction_ratio": "stiction ratio", "reaction": "reaction torque from"}


def value_text(value: Any) -> str:
    """A results.json value in prose: numbers by :func:`fmt`, lists comma-separated, mappings as
    'key = value; …' — never Python's own text of a dict or list."""
    if isinstance(value, dict):
        return "; ".join(f"{k} = " + (f"({value_text(v)})" if isinstance(v, dict) else value_text(v))
                         for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(value_text(v) for v in value)
    if isinstance(value, str):
        return value
    return fmt(value) if value is not None else "none"


def settings_text(config: dict[str, Any]) -> str:
    """A configuration of the rig's unknowns as 'gain reading mm-mNm, estimator …, string damping ζ_s 0.6, …'."""
    return ", ".join(f"{_SETTING_LABELS.get(k, k)} {value_text(v)}" for k, v in config.items())


def early_settling(res: dict[str, Any], table: dict[str, Any]) -> str:
    """Why an actual t_f can be shorter than the calculated one, with the rows of ``table`` (one
    controller's longest-move table) where it is; '' where no row is."""
    rows = [(n, r) for n, r in table.items() if r.get("source") == "tracked" and r.get("tf_actual_s") is not None
            and r.get("tf_calc_s") is not None and r["tf_actual_s"] < r["tf_calc_s"]]
    if not rows:
        return ""
    i = res["reference"]["longest_index"]
    a, b = res["meta"]["sequence_mm"][i]
    which = ", ".join(f"{n} {fmt(r['tf_actual_s'], 1e3)} ms < {fmt(r['tf_calc_s'], 1e3)} ms" for n, r in rows)
    return (f"Actual t_f below calculated t_f ({which}) is not an error: actual t_f is the first time after which "
            "the payload stays inside the move's settling band — max(2 % of the step, two encoder counts, the "
            f"friction dead band at the goal), at least {fmt(0.02 * abs(b - a))} mm on {a:g}→{b:g} mm "
            "(docs/testbed.md §4) — and a plan's last part creeps into that band before the plan ends.")
