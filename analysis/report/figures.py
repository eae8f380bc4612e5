"""The ten figures of the report, drawn from an :class:`~tsa_topp.analysis.report.experiment.Experiment`.

Each ``fig_*`` function returns a matplotlib Figure of :data:`FIGSIZE` inches at :data:`DPI` (so
every PNG is exactly 800 × 500 px); :func:`save_all` writes them as PNG and SVG. Units at this edge
only: ms, mm, mN·m. A figure draws what the experiment holds: a planner that failed on a move is
left out of that move (and said so on the figure), never replaced by made-up curves. matplotlib is imported here only (object API, no pyplot), and this module
only by the report and the notebooks.
"""
from __future__ import annotations

import math

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from tsa_topp.constraints import TimeScaling

from ..sweep import steps
from .claims import median_is_bound
from .experiment import REFERENCE_PLANNER, Experiment
from .parts import Comparison, PlanTimes
from .sections.outline import Section
from .sections.page import FigureFile

__all__ = ["FIGSIZE", "DPI", "TEXT_PT", "FIGURES", "FigureSpec", "save_all", "headline_planners", "fig_headline", "fig_distributions", "fig_phase_plane",
           "fig_time_scaling", "fig_tracking", "fig_torque_power", "fig_stability", "fig_pareto", "fig_plan_time",
           "fig_pair", "fig_identification_fit", "fig_identification_residuals", "save_identification"]

FIGSIZE = (8.0, 5.0)  # inches
DPI = 100
MS, MM, MNM = 1e3, 1e3, 1e3  # display scale factors: s -> ms, m -> mm, N·m -> mN·m
_DWELL = 0.05  # s of rest drawn between moves when a sequence is shown from its plans only
#: Font size of every legend, tick label and note [pt]: readable at 100 % zoom of the 800 × 500 px PNG.
TEXT_PT = 9


def _figure(rows: int = 1, sharex: bool = True):
    # the object API, not pyplot: no global figure registry, no backend switch (a notebook keeps its
    # inline backend and still displays these figures)
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)  # the Agg canvas, explicitly: no display needed, same pixels everywhere
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)
    return fig, list(axes[:, 0])


def _label(name: str) -> str:
    return f"{name} (bang-bang)" if name == REFERENCE_PLANNER else name


def _style_handles(*styles: tuple[str, str]) -> list:
    """Legend entries for line styles alone (grey): ``(linestyle, meaning)``."""
    return [Line2D([], [], color="0.35", ls=ls, lw=1.2, label=text) for ls, text in styles]


def _legend_right(ax, handles: list | None = None, **kw) -> None:
    """A legend outside the axes on the right (tight_layout makes room): long legends at a readable
    size never cover the curves."""
    if handles is None:
        ax.legend(fontsize=TEXT_PT, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)
    else:
        ax.legend(handles=handles, fontsize=TEXT_PT, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0, **kw)


def fig_headline(exp: Experiment):
    """(1) Bang-bang against the smooth plans on the longest move: tracked X(t) against each plan,
    with the string tension beneath (default rig, reference gains); every planner of the headline
    table that planned the move, one colour each (dashed: its plan, solid: tracked)."""
    fig, (ax_x, ax_t) = _figure(2)
    i = exp.longest
    tr = exp.transitions[i]
    lim = tr.limits
    colours: list = []
    for name in headline_planners(exp):
        traj, trk = exp.plans[name][i], (exp.tracks.get(name) or [None] * (i + 1))[i]
        t = np.linspace(0.0, traj.duration if trk is None else trk.duration, 800)
        (line,) = ax_x.plot(t, traj.evaluate(t).X * MM, "--", lw=0.9)
        if trk is not None:
            ax_x.plot(trk.t, trk.X * MM, lw=1.3, color=line.get_color())
            ax_t.plot(trk.t, trk.tension, lw=1.1, color=line.get_color())
        colours.append(Line2D([], [], color=line.get_color(), lw=2.0,
                              label=_label(name) + ("" if trk is not None else " (plan only)")))
    ax_x.axhline(tr.goal * MM, color="0.5", lw=0.6)
    ax_t.axhline(lim.min_tension, color="r", lw=1)
    ax_t.axhline(0.0, color="0.5", lw=0.6)
    ax_x.set_ylabel("X [mm]", fontsize=TEXT_PT)
    ax_t.set_ylabel("tension T [N]", fontsize=TEXT_PT)
    ax_t.set_xlabel("t [s]", fontsize=TEXT_PT)
    _legend_right(ax_x, colours)
    _legend_right(ax_t, _style_handles(("--", "plan"), ("-", "tracked"))
                  + [Line2D([], [], color="r", lw=1, label=f"T_min = {lim.min_tension:g} N")])
    for ax in (ax_x, ax_t):
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=TEXT_PT)
    ax_x.set_xlim(0.0, min(0.8, max((r[i].duration for r in exp.tracks.values() if r and r[i] is not None),
                                    default=0.8)))
    R = (exp.results.get("meta", {}).get("draws") or {}).get("count")
    ax_x.set_title(f"{tr.start * MM:g} → {tr.goal * MM:g} mm on the default rig: bang-bang against smooth plans"
                   + (f" (draw 0 of {R})" if R else ""), fontsize=10)
    fig.tight_layout()
    return fig


#: (key, part, axis label, scale) of the distribution figure's panels
_DIST_PANELS = (("kappa_t", "kappa", "κ_t [-]", 1.0), ("kappa_P", "kappa", "κ_P [-]", 1.0),
                ("overshoot_pct", "longest", "overshoot [%]", 1.0), ("slack_time_s", "longest", "slack [ms]", MS),
                ("tension_min_N", "longest", "min tension [N]", 1.0))


def fig_distributions(exp: Experiment):
    """(2) The comparison over the admissible rigs (blue) and the model-error plants (orange), per
    planner: every configuration a dot, the default rig a black diamond."""
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(_DIST_PANELS), squeeze=False)[0]
    cmp = exp.comparison or Comparison(rig={})
    default = cmp.default_comparison or {}
    sets = (("admissible", cmp.admissible.get("records", []), "tab:blue"),
            ("model error", cmp.model_error.get("records", []), "tab:orange"))
    # every planner of the headline the comparison holds (the bang-bang reference and the compared ones)
    compared = set(default.get("longest", {})) | {n for _, recs, _ in sets for r in recs for n in r.get("longest", {})}
    names = [n for n in headline_planners(exp) if n in compared or n == REFERENCE_PLANNER] or [REFERENCE_PLANNER]
    rng = np.random.default_rng(0)   # jitter only
    for ax, (key, part, label, scale) in zip(axes, _DIST_PANELS):
        shown = [n for n in names if part == "longest" or n != REFERENCE_PLANNER]
        for j, name in enumerate(shown):
            for off, (set_name, records, colour) in zip((-0.17, 0.17), sets):
                # a configuration whose median is a bound (censored draws) is not a value to plot
                vals = [r[part][name][key] for r in records
                        if name in r.get(part, {}) and not median_is_bound(r, name, key)]
                vals = np.array([v for v in vals if v is not None], dtype=float) * scale
                if vals.size:
                    ax.plot(j + off + rng.uniform(-0.07, 0.07, vals.size), vals, "o", ms=2.5, alpha=0.5,
                            color=colour, label=set_name if j == 0 else None)
            d = default.get(part, {}).get(name, {}).get(key)
            if d is not None:
                ax.plot(j, d * scale, "kD", ms=5, label="default rig" if j == 0 else None)
        ax.set_xticks(range(len(shown)))
        ax.set_xticklabels(["bang-bang" if n == REFERENCE_PLANNER else n for n in shown], rotation=90, fontsize=TEXT_PT)
        ax.set_title(label, fontsize=TEXT_PT)
        ax.tick_params(axis="y", labelsize=TEXT_PT)
        ax.grid(alpha=0.3)
    # the legend names every set drawn, whichever planner's panel it first appears in
    handles = [Line2D([], [], ls="", marker="o", ms=4, color=colour, alpha=0.6, label=set_name)
               for set_name, records, colour in sets if records]
    if default:
        handles.append(Line2D([], [], ls="", marker="D", ms=5, color="k", label="default rig"))
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=TEXT_PT)
    fig.suptitle("The comparison over every admissible rig and under model error", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    return fig


def fig_phase_plane(exp: Experiment):
    """(5) Phase plane (s, ṡ): admissible region shaded, constraint curves dashed, the plans solid."""
    fig, (ax,) = _figure()
    prof, tr = exp.profile, exp.transitions[exp.longest]
    speed = TimeScaling(tr, prof.s).sd_max()
    ax.fill_between(prof.s, 0.0, prof.sd_ceiling, color="tab:blue", alpha=0.10,
                    label="admissible: ṡ ≤ min(speed ceiling, MVC)")
    ax.fill_between(prof.s, 0.0, prof.sd_backward, color="tab:blue", alpha=0.12,
                    label="controllable: can still stop at the goal")
    ax.plot(prof.s, prof.sd, color="0.2", lw=2.6, label=_label(REFERENCE_PLANNER))
    # constraint curves on top of the plans (zorder) so the dashes stay visible where they coincide
    ax.plot(prof.s, speed, "k--", lw=1, zorder=4, label="motor speed ceiling J θ̇ₙ/|Δ| (E13)")
    mvc = prof.sd_ceiling < speed * (1 - 1e-9)
    if np.any(mvc):
        ax.plot(prof.s, np.where(mvc, prof.sd_ceiling, np.nan), "r--", lw=1, zorder=4, label="torque/tension MVC")
    below = prof.sd_backward < prof.sd_ceiling * (1 - 1e-9)  # where it is not the roof itself
    ax.plot(prof.s, np.where(below, prof.sd_backward, np.nan), "--", color="tab:purple", lw=1.2, zorder=4,
            label="max-deceleration curve (from rest at the goal)")
    for name in exp.smooth_planners():
        traj = exp.plans[name][exp.longest]
        t = np.linspace(0.0, traj.duration, 800)
        s, sd, _ = traj.path(t)
        ax.plot(s, sd, lw=1.5, label=name)
    if not exp.smooth_planners():
        ax.text(0.5, 0.04, "every smooth planner failed on this move", transform=ax.transAxes,
                ha="center", fontsize=TEXT_PT, color="0.3")
    top = float(np.nanmax(prof.sd)) * 1.35
    ax.set_ylim(0.0, top)
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("path parameter s [-]")
    ax.set_ylabel("ṡ [1/s]")
    ax.set_title(f"Phase plane, {tr.start * MM:g} → {tr.goal * MM:g} mm")
    ax.legend(fontsize=TEXT_PT, loc="upper right")
    fig.tight_layout()
    return fig


def fig_time_scaling(exp: Experiment):
    """(6) s(t), ṡ(t), s̈(t) of every plan of the longest move."""
    fig, axes = _figure(3)
    for name, plans in exp.plans.items():
        traj = plans[exp.longest]
        if traj is None:
            continue
        smp = traj.dense(3000)
        d = traj.transition.delta
        s = (smp.X - traj.transition.start) / d
        for ax, y in zip(axes, (s, smp.Xd / d, smp.Xdd / d)):
            ax.plot(smp.t * MS, y, lw=1.4 if name == REFERENCE_PLANNER else 1.2, label=_label(name))
    for ax, lab in zip(axes, ("s [-]", "ṡ [1/s]", "s̈ [1/s²]")):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=TEXT_PT)
    axes[-1].set_xlabel("t [ms]")
    tr = exp.transitions[exp.longest]
    axes[0].set_title(f"Time scaling, {tr.start * MM:g} → {tr.goal * MM:g} mm")
    fig.tight_layout()
    return fig


def headline_planners(exp: Experiment) -> list[str]:
    """Every planner of the headline table that planned the longest move, bang-bang first."""
    names = [REFERENCE_PLANNER] if REFERENCE_PLANNER in exp.plans else []
    names += [n for n in exp.plans if n != REFERENCE_PLANNER]
    return [n for n in names if exp.plans[n][exp.longest] is not None]


def _shown_planners(exp: Experiment) -> list[str]:
    names = [REFERENCE_PLANNER] if REFERENCE_PLANNER in exp.plans else []
    return names + exp.smooth_planners()[:2]


def _sequence_series(exp: Experiment, name: str, quantity: str, moves: list[int] | None = None,
                     tracks: dict | None = None):
    """Planned and tracked series of one planner over ``moves`` (default: all), end to end from t = 0;
    tracked under ``tracks`` (default ``exp.tracks``, the reference gains; ``exp.lqr_tracks``: LQR).

    Returns (t_plan, y_plan, t_tracked, y_tracked, failed): the concatenation up to the first move the
    planner failed on (``failed`` is its index, None if none); tracked arrays are None if not tracked.
    """
    t_plan, y_plan, t_trk, y_trk = [], [], [], []
    offset, failed = 0.0, None
    tracks = (exp.tracks if tracks is None else tracks).get(name) or [None] * len(exp.transitions)
    for i in range(len(exp.transitions)) if moves is None else moves:
        traj, trk = exp.plans[name][i], tracks[i]
        if traj is None:
            failed = i
            break
        window = traj.duration + _DWELL
        if trk is not None:
            window = trk.duration
            t_trk.append(offset + trk.t)
            y_trk.append(getattr(trk, quantity))
        t = np.linspace(0.0, window, 600)
        t_plan.append(offset + t)
        y_plan.append(getattr(traj.evaluate(t), quantity))
        offset += window
    cat = lambda parts: np.concatenate(parts) if parts else None  # noqa: E731
    return cat(t_plan), cat(y_plan), cat(t_trk), cat(y_trk), failed


def fig_tracking(exp: Experiment):
    """(3) Tracked X(t) against the plans over the whole sequence, under the reference gains and
    (dotted, when run) the LQR gain schedule: both share the plans' time axis (equal records per move)."""
    shown = _shown_planners(exp)
    fig, axes = _figure(max(1, len(shown)))
    for ax, name in zip(axes, shown):
        tp, yp, tt, yt, failed = _sequence_series(exp, name, "X")
        if tp is not None:
            ax.plot(tp, yp * MM, "k--", lw=1, label=f"{_label(name)} plan")
        if tt is not None:
            ax.plot(tt, yt * MM, lw=1.2, label=f"{name} tracked, reference gains")
        if exp.lqr_tracks:
            _, _, tl, yl, _ = _sequence_series(exp, name, "X", tracks=exp.lqr_tracks)
            if tl is not None:
                ax.plot(tl, yl * MM, ":", lw=1.2, label=f"{name} tracked, LQR schedule")
        if failed is not None:
            ax.text(0.98, 0.05, f"{name} failed on move {failed + 1}: sequence drawn up to it",
                    transform=ax.transAxes, ha="right", fontsize=TEXT_PT, color="r")
        ax.set_ylabel("X [mm]")
        ax.legend(fontsize=TEXT_PT, loc="upper right")
        ax.grid(alpha=0.3)
    axes[0].set_title("Tracked X against the plans over the sequence (one continuous chained run)", fontsize=10)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def fig_torque_power(exp: Experiment):
    """(4) Motor torque and mechanical power on the longest move (plan and tracked), with the limits."""
    fig, (ax_q, ax_p) = _figure(2)
    lim = exp.transitions[0].limits
    for name in _shown_planners(exp):
        for ax, q, scale in ((ax_q, "torque", MNM), (ax_p, "power", 1.0)):
            tp, yp, tt, yt, _ = _sequence_series(exp, name, q, [exp.longest])
            (line,) = ax.plot(tp, yp * scale, "--", lw=0.9, label=f"{_label(name)} plan")
            if tt is not None:
                ax.plot(tt, yt * scale, lw=1.1, color=line.get_color(), label=f"{name} tracked")
    for sgn in (1, -1):
        ax_q.axhline(sgn * lim.max_torque * MNM, color="r", lw=1,
                     label=f"±τₙ = {lim.max_torque * MNM:g} mN·m" if sgn > 0 else None)
    ax_q.set_ylabel("torque τ [mN·m]")
    ax_p.set_ylabel("power τ θ̇ [W]")
    ax_p.set_xlabel("t [s]")
    for ax in (ax_q, ax_p):
        _legend_right(ax)
        ax.grid(alpha=0.3)
    tr = exp.transitions[exp.longest]
    ax_q.set_title(f"Motor torque and power, {tr.start * MM:g} → {tr.goal * MM:g} mm "
                   "(tracked: the driver saturates at its own bound)", fontsize=10)
    fig.tight_layout()
    return fig


def fig_stability(exp: Experiment):
    """(7) Stability map over the contraction: least-damped mode (ζ, ω_n) and the loop margins."""
    fig, (ax_z, ax_m) = _figure(2)
    st = exp.results["stability"]
    x = np.asarray(st["X0_m"]) * MM
    zeta = np.asarray(st["damping_ratio_least"])
    ax_z.plot(x, zeta, "o-", ms=3, label="reference gains: least-damped ζ")
    ax_z.plot(x, st["lqr_damping_ratio_least"], "s-", ms=3, label="LQR schedule: least-damped ζ")
    bad = ~np.asarray(st["stable"], dtype=bool)
    if np.any(bad):
        ax_z.plot(x[bad], zeta[bad], "rx", ms=7, label="unstable (|z| ≥ 1)")
    ax_z.axhline(0.0, color="r", lw=1)
    ax_z.set_ylabel("damping ratio ζ [-]")
    ax_w = ax_z.twinx()
    ax_w.plot(x, np.asarray(st["wn_least_rad_s"]) / (2 * np.pi), ":", color="0.4", lw=1.2,
              label="reference gains: its ω_n / 2π")
    ax_w.set_ylabel("ω_n / 2π [Hz]")
    ax_w.legend(fontsize=TEXT_PT, loc="lower right")
    for key, lab, mk in (("gain_margin_dB", "gain margin [dB]", "o-"), ("phase_margin_deg", "phase margin [deg]", "s-"),
                         ("lqr_gain_margin_dB", "LQR gain margin [dB]", "o:"),
                         ("lqr_phase_margin_deg", "LQR phase margin [deg]", "s:")):
        y = np.array([np.nan if v is None else v for v in st[key]], dtype=float)
        ax_m.plot(x, y, mk, ms=3, label=lab)
    ax_m.axhline(0.0, color="r", lw=1)
    ax_m.set_xlabel("contraction X₀ [mm]")
    ax_m.set_ylabel("margin")
    for ax in (ax_z, ax_m):
        ax.legend(fontsize=TEXT_PT, loc="upper left" if ax is ax_z else "best")
        ax.grid(alpha=0.3)
    ax_z.set_title("Linearized closed loop over the stroke (1 kHz ZOH, one-sample delay)", fontsize=10)
    fig.tight_layout()
    return fig


def fig_pareto(exp: Experiment):
    """(8) Pareto front t_f versus peak jerk, with the bang-bang t_f* as the wall."""
    fig, (ax,) = _figure()
    par = exp.pareto
    tf_star = par.tf_star_s * MS
    for name, e in par.planners.items():
        pts = [(t, j) for t, j in zip(e.tf_s, e.jerk_peak_1khz_m_s3) if j is not None]
        if pts:
            t, j = np.array(sorted(pts)).T
            ax.plot(t * MS, j, "o-", ms=4, label=f"{name} (sweep of {e.option})")
    bang = exp.sequence.records[REFERENCE_PLANNER][exp.longest] if REFERENCE_PLANNER in exp.sequence.records else {"error": ""}
    if "error" not in bang:
        ax.plot(bang["tf_s"] * MS, bang["jerk_peak_1khz_m_s3"], "k*", ms=10, label="bang-bang plan")
    ax.axvline(tf_star, color="k", lw=1.5, ls="--", label=f"t_f* = {tf_star:.2f} ms (bang-bang, jerk unbounded)")
    ax.set_yscale("log")
    ax.set_xlabel("t_f [ms]")
    ax.set_ylabel("peak payload jerk at 1 kHz [m/s³]")
    tr = exp.transitions[exp.longest]
    ax.set_title(f"Smoothness against time, {tr.start * MM:g} → {tr.goal * MM:g} mm")
    ax.legend(fontsize=TEXT_PT)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def fig_plan_time(exp: Experiment):
    """(9) Plan time versus discretization size N, per planner (log-log, median with min–max)."""
    fig, (ax,) = _figure()
    times = exp.plan_times or PlanTimes({}, {})
    for name, e in times.vs_n.items():
        if not e["n"]:
            continue
        med = np.asarray(e["median_s"]) * MS
        err = [med - np.asarray(e["min_s"]) * MS, np.asarray(e["max_s"]) * MS - med]
        bars = ax.errorbar(e["n"], med, yerr=err, marker="o", ms=4, capsize=2, label=f"{name} (N = {e['option']})")
        ax.plot(e["n"], np.asarray(e["first_call_s"]) * MS, "x:", color=bars[0].get_color(), lw=0.8,
                label=f"{name}, first call (builds)")
    for name, e in times.default.items():
        if name not in times.vs_n and "median_s" in e:
            ax.axhline(e["median_s"] * MS, ls=":", lw=1.2, label=f"{name} (no N)", color="0.3")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("N (intervals or gridpoints)")
    ax.set_ylabel("plan time [ms]")
    ax.set_title("Plan time per planner on the longest move (median, min–max of repeated calls)", fontsize=10)
    ax.legend(fontsize=TEXT_PT)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def fig_pair(exp: Experiment):
    """(10) The antagonistic pair on its first reference move: q(t) tracked against each plan, both
    tensions, both motor torques, bang-bang against smooth (part ``pair``)."""
    fig, (ax_q, ax_t, ax_u) = _figure(3)
    shown = [n for n in ("phase-plane", "ocp-jerk") if n in exp.pair_tracks]
    if not shown:
        ax_q.text(0.5, 0.5, "pair part not run", ha="center", va="center", transform=ax_q.transAxes)
    colours: list = []
    for name in shown:
        trk = exp.pair_tracks[name][0]
        label = _label(name)
        (line,) = ax_q.plot(trk.t, np.degrees(trk.q_ref), "--", lw=0.9)
        c = line.get_color()
        ax_q.plot(trk.t, np.degrees(trk.q), lw=1.3, color=c)
        colours.append(Line2D([], [], color=c, lw=2.0, label=label))
        for i, style in ((0, "-"), (1, ":")):
            ax_t.plot(trk.t, trk.tension[:, i], style, lw=1.1, color=c)
            ax_u.plot(trk.t, trk.torque[:, i] * MNM, style, lw=1.0, color=c)
    if shown:
        trk = exp.pair_tracks[shown[0]][0]
        tr = trk.trajectory.transition
        ax_t.axhline(tr.limits.side_1.min_tension, color="r", lw=0.8)
        for sgn in (1, -1):
            ax_u.axhline(sgn * tr.limits.side_1.max_torque * MNM, color="r", lw=0.8)
        _legend_right(ax_q, colours + _style_handles(("--", "plan"), ("-", "tracked")))
        _legend_right(ax_t, _style_handles(("-", "string 1"), (":", "string 2"))
                      + [Line2D([], [], color="r", lw=0.8, label=f"T_min = {tr.limits.side_1.min_tension:g} N")])
        _legend_right(ax_u, _style_handles(("-", "motor 1"), (":", "motor 2"))
                      + [Line2D([], [], color="r", lw=0.8, label=f"±τₙ = {tr.limits.side_1.max_torque * MNM:g} mN·m")])
        ax_q.set_title(f"Antagonistic pair, {math.degrees(tr.start):g}° → {math.degrees(tr.goal):g}°, default rig "
                       "(string 1 solid, string 2 dotted)", fontsize=10)
        ax_q.set_xlim(0.0, min(trk.duration, 4.0 * trk.trajectory.duration))
    ax_q.set_ylabel("q [deg]")
    ax_t.set_ylabel("tension [N]")
    ax_u.set_ylabel("torque [mN·m]")
    ax_u.set_xlabel("t [s]")
    for ax in (ax_q, ax_t, ax_u):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the report: its file stem, drawing function, caption and section.

    ``{draws}`` in a caption is the number of realizations R (the tracked figures draw draw 0)."""

    stem: str
    draw: Callable[[Experiment], Figure]
    caption: str
    section: Section


#: The report's figures in drawing order; each is placed in its own section by :class:`Section` member.
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig1_tracking", fig_headline, "Bang-bang against smooth plans on 5 → 30 mm, default rig: tracked "
               "X(t) against each plan, string tension beneath (draw 0 of the {draws} draws)", Section.HEADLINE),
    FigureSpec("fig2_distributions", fig_distributions, "κ_t, κ_P, overshoot, slack and minimum tension over every "
               "admissible rig and the model-error plants (each a configuration's median over its draws; medians "
               "that are bounds left out), the default rig's median over {draws} draws marked", Section.SPREAD),
    FigureSpec("fig3_sequence", fig_tracking, "Tracked X(t) against the plans over the sequence, reference gains "
               "and LQR gain schedule (draw 0 of the {draws} draws)", Section.MOVES),
    FigureSpec("fig4_torque_power", fig_torque_power, "Motor torque and power on the longest move, with the torque "
               "limit (tracked under the reference gains, draw 0 of the {draws} draws)", Section.LONGEST),
    FigureSpec("fig5_phase_plane", fig_phase_plane, "Phase plane (s, ṡ) of the bang-bang and smoothed plans",
               Section.PHASE_PLANE),
    FigureSpec("fig6_time_scaling", fig_time_scaling, "s(t), ṡ(t), s̈(t) of the plans on the longest move",
               Section.PHASE_PLANE),
    FigureSpec("fig7_stability", fig_stability, "Stability map over the contraction (the loop with its estimator)",
               Section.STABILITY),
    FigureSpec("fig8_pareto", fig_pareto, "Pareto front t_f versus peak jerk, t_f* as the wall", Section.PARETO),
    FigureSpec("fig9_plan_time", fig_plan_time, "Plan time versus N per planner (log-log)", Section.PLAN_TIMES),
    FigureSpec("fig10_pair", fig_pair, "The antagonistic pair, bang-bang against smooth: tracked q(t) against each "
               "plan, both tensions, both motor torques (default rig)", Section.PAIR),
)


def save_all(exp: Experiment, outdir: str | Path, progress: bool = False) -> list[FigureFile]:
    """Draw every figure of :data:`FIGURES` and write ``<stem>.png`` and ``<stem>.svg`` into ``outdir``
    (``progress``: one step per figure on the report's progress display).

    Returns
    -------
    list[FigureFile] — the figures written, in drawing order
    """
    out = Path(outdir)
    written = []
    draws = (exp.results.get("meta", {}).get("draws") or {}).get("count", "n/a")
    for spec in steps(FIGURES, "tsa-topp report: drawing the figures", progress, unit="figure"):
        fig = spec.draw(exp)
        fig.savefig(out / f"{spec.stem}.png", dpi=DPI)
        fig.savefig(out / f"{spec.stem}.svg")
        written.append(FigureFile(spec.stem, f"{spec.stem}.png", f"{spec.stem}.svg", spec.caption.format(draws=draws),
                                  spec.section))
    return written


# --- identification (tsa-topp identify --report): drawn from analysis.identify.fit.fit_series --------

_ID_SCALE = {"m": (MM, "mm"), "N": (1.0, "N"), "N·m": (MNM, "mN·m")}


def fig_identification_fit(series: list, title: str = "identification: measured and model"):
    """Measured and identified model of each relation over time (one panel per channel), the
    samples the fit used drawn solid. ``series``: :class:`~tsa_topp.analysis.identify.fit.FitSeries`."""
    channels = list(dict.fromkeys(s.channel for s in series))
    fig, axes = _figure(len(channels))
    for ax, ch in zip(axes, channels):
        for s in (s for s in series if s.channel == ch):
            k, (unit, name) = s.used, _ID_SCALE[s.unit]
            ax.plot(s.t, s.measured * unit, lw=0.6, color="0.6", label=f"{s.log}: measured")
            ax.plot(s.t, np.where(k, s.model, np.nan) * unit, lw=0.8, label="model (samples fitted)")
            ax.set_ylabel(f"{ch} [{name}]")
    axes[0].set_title(title)
    axes[0].legend(fontsize=TEXT_PT, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def fig_identification_residuals(series: list, title: str = "identification: residuals"):
    """Residual (measured − model) of each relation over time on the samples fitted, per log."""
    channels = list(dict.fromkeys(s.channel for s in series))
    fig, axes = _figure(len(channels))
    for ax, ch in zip(axes, channels):
        for s in (s for s in series if s.channel == ch):
            unit, name = _ID_SCALE[s.unit]
            r = np.where(s.used, s.measured - s.model, np.nan) * unit
            rms = float(np.sqrt(np.nanmean(r**2))) if np.any(s.used) else math.nan
            ax.plot(s.t, r, lw=0.6, label=f"{s.log}: RMS {rms:.3g} {name}")
            ax.set_ylabel(f"{ch} residual [{name}]")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.legend(fontsize=TEXT_PT, loc="upper right")
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def save_identification(fit: list, validation: list, outdir: str | Path) -> list[str]:
    """Write the fit and residual figures (and the validation's, if any) as PNG; returns the paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    figs = {"fit": fig_identification_fit(fit), "residuals": fig_identification_residuals(fit)}
    if validation:
        figs["validation"] = fig_identification_fit(validation, "validation (a log the fit did not use)")
        figs["validation_residuals"] = fig_identification_residuals(validation, "validation: residuals")
    paths = []
    for name, fig in figs.items():
        path = out / f"identification_{name}.png"
        fig.savefig(path)
        paths.append(str(path))
    return paths
