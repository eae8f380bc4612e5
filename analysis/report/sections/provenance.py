"""Parameters and provenance: the sequence, the device, limits, planners, testbed set-up, sizes, versions."""
from __future__ import annotations

from typing import Any

from ..experiment import LQR_KEY
from .cells import fmt, tracking_mode, value_text
from .outline import Section
from .page import Block, Heading, Paragraph, Table

__all__ = ["provenance_blocks"]

_PARAM_ROWS = (  # (field, symbol, display scale, unit)
    ("length", "L", 1e3, "mm"), ("radius", "r", 1e3, "mm"), ("mass", "m", 1.0, "kg"),
    ("inertia", "I", 1e7, "g·cm²"), ("motor_coulomb", "τ_c", 1e3, "mN·m"),
    ("motor_viscous", "b_θ", 1e6, "µN·m·s/rad"), ("payload_coulomb", "F_c", 1.0, "N"),
    ("payload_viscous", "b_X", 1.0, "N·s/m"), ("k_radial", "K_r*", 1e-3, "(E10, ×10³)"),
    ("k_axial", "K_L*", 1e-3, "(E10, ×10³)"), ("gravity", "g", 1.0, "m/s²"),
)



# --- the report ------------------------------------------------------------------------------------
def provenance_blocks(res: dict[str, Any]) -> list[Block]:
    meta = res["meta"]
    B: list[Block] = [Heading(2, Section.PROVENANCE.title)]
    seq = ", ".join(f"{a:g}→{b:g}" for a, b in meta["sequence_mm"])
    i = res["reference"]["longest_index"]
    B.append(Paragraph(f"Reference sequence (mm, rest to rest, chained): {seq}. The per-planner tables are for the longest "
                   f"move, {meta['sequence_mm'][i][0]:g}→{meta['sequence_mm'][i][1]:g} mm. Parameters from: "
                   f"{meta['params_source']}."))
    p = meta["params_SI"]
    B.append(Table(["parameter", "value", "unit"], [[sym, fmt(p[f], sc), unit] for f, sym, sc, unit in _PARAM_ROWS]))
    lim = meta["limits_SI"]
    B.append(Paragraph(f"Limits: |τ| ≤ {fmt(lim['max_torque'], 1e3)} mN·m, |θ̇| ≤ {fmt(lim['max_speed'])} rad/s, "
                   f"T ≥ {fmt(lim['min_tension'])} N."))
    B.append(Table(["planner", "smooth", "description"],
                    [[n, fmt(d["smooth"]), d["description"]] for n, d in meta["planners"].items()]))
    setup = meta.get("tracking_setup")
    if setup:
        B.append(Paragraph(f"Simulated testbed (tsa_topp.analysis.testbed.draws.track_chains on the default rig, SI; "
                       f"draw 0's set-up, its noise levels the draws'): gains {value_text(setup['gains'])}. Plant: "
                       f"{value_text(setup['plant'])}. Sensors: {value_text(setup['sensors'])}. {tracking_mode(res)}"))
    lqr_setup = (res.get(LQR_KEY) or {}).get("tracking_setup")
    if lqr_setup:
        B.append(Paragraph(f"Second controller: the {res[LQR_KEY]['controller']}, gains {value_text(lqr_setup['gains'])}, "
                       "designed on the same plant and run on the same plant and sensors, the same chained "
                       "runs, record lengths and draws; its tables are labelled 'LQR gain schedule' "
                       f"(results.json key {LQR_KEY})."))
    cfg = meta["config"]
    B.append(Paragraph(f"Sizes: plan times over {cfg['repeats']} repeated calls, N ∈ {{{value_text(cfg['n_values'])}}}; Pareto "
                   f"sweeps at {value_text(cfg['sweep_factors'])} × each planner's default; t_f* from the phase plane "
                   f"at K = {res['reference']['gridpoints']}; {cfg.get('model_error_plants')} model-error plants; "
                   f"{cfg.get('draws')} draws of every tracked run (the facts, the default rig under both "
                   f"controllers, every model-error plant and ablation); run time {fmt(meta.get('runtime_s'))} s."))
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
    B.append(Paragraph(f"Versions: {vers}."))
    return B
