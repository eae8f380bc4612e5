"""Reading report.md back: its tables, sections and cells, checked against results.json.

The headers and display scales are written out here, not imported from the report, so the tests
check the report against its own statement of units.
"""
from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import pytest

from tsa_topp.analysis.cli.main import main

__all__ = ["FIGURE_STEMS", "HEADLINE", "PROVENANCE", "PNG_SIZE", "LONGEST", "KAPPA", "QUICK_DRAWS", "TIMES",
           "HEADLINE_KEYS", "PAIR", "run", "md_tables", "table_with", "section", "spread_cell", "same_spread",
           "check_longest", "check_kappa", "check_moves", "same", "png_size", "numbers", "h2_md", "made_up"]

FIGURE_STEMS = ("fig1_tracking", "fig2_distributions", "fig3_sequence", "fig4_torque_power", "fig5_phase_plane",
                "fig6_time_scaling", "fig7_stability", "fig8_pareto", "fig9_plan_time", "fig10_pair")


HEADLINE = "Headline: bang-bang against smooth plans on the default rig"


PROVENANCE = "Parameters and provenance"


PNG_SIZE = (800, 500)  # 8 x 5 in at 100 dpi


# header of report.md -> (key in the json row, factor from SI to the displayed unit); written out
# here, not imported, so the test checks the report against its own statement of units.
LONGEST = {
    "calculated t_f [ms]": ("tf_calc_s", 1e3), "t_f / t_f* [-]": ("tf_over_star", 1.0),
    "actual t_f [ms]": ("tf_actual_s", 1e3), "overshoot [%]": ("overshoot_pct", 1.0),
    "T min [N]": ("tension_min_N", 1.0), "T max [N]": ("tension_max_N", 1.0),
    "τ min [mN·m]": ("torque_min_Nm", 1e3), "τ max [mN·m]": ("torque_max_Nm", 1e3),
    "RMS power [W]": ("rms_power_W", 1.0), "slack time [ms]": ("slack_time_s", 1e3),
}


# header -> (median key, interval key or None)
KAPPA = {"κ_t tracked (E18) [-]": ("kappa_t_tracked", "kappa_t_interval"),
         "κ_P tracked (E19) [-]": ("kappa_P_tracked", "kappa_P_interval"),
         "κ_t planned [-]": ("kappa_t_plan", None), "κ_P planned [-]": ("kappa_P_plan", None)}


QUICK_DRAWS = 4   # the quick report's R (ExperimentConfig.for_mode(True)), written out here


TIMES = {"median [ms]": "median_s", "min [ms]": "min_s", "max [ms]": "max_s", "first call [ms]": "first_call_s"}


HEADLINE_KEYS = {"calculated t_f [ms]": ("table", "tf_calc_s", 1e3, None),
                 "actual t_f [ms]": ("table", "tf_actual_s", 1e3, "settling_time_s"),
                 "overshoot [%]": ("table", "overshoot_pct", 1.0, "overshoot_pct"),
                 "min tension [N]": ("table", "tension_min_N", 1.0, "tension_min_N"),
                 "slack [ms]": ("table", "slack_time_s", 1e3, "slack_time_s"),
                 "RMS power [W]": ("table", "rms_power_W", 1.0, "rms_power_W"),
                 "κ_t [-]": ("kappa", "kappa_t_tracked", 1.0, "kappa_t"),
                 "κ_P [-]": ("kappa", "kappa_P_tracked", 1.0, "kappa_P")}


# header of the pair table -> (key in results.json "pair" move rows, SI -> displayed unit), written out here
PAIR = {"calculated t_f [ms]": ("planned_tf_s", 1e3), "actual t_f [ms]": ("settling_time_s", 1e3),
        "overshoot [%]": ("overshoot_pct", 1.0), "max tracking error of q [°]": ("max_tracking_error_rad", 57.29577951308232),
        "T₁ min [N]": ("tension_min_1_N", 1.0), "T₂ min [N]": ("tension_min_2_N", 1.0),
        "slack 1 [ms]": ("slack_time_1_s", 1e3), "slack 2 [ms]": ("slack_time_2_s", 1e3),
        "motor energy, both [J]": ("energy_J", 1.0)}


def run(out: Path, *extra: str) -> int:
    return main(["report", "--quick", "--no-progress", "--out", str(out), *extra])


def md_tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table: (header cells, body rows)."""
    tables, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            head = [c.strip() for c in line.strip("|").split("|")]
            body = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                body.append([c.strip() for c in row.strip("|").split("|")])
            tables.append((head, body))
    return tables


def table_with(text: str, header: str):
    matches = [t for t in md_tables(text) if header in t[0]]
    assert matches, f"no table with column {header!r} in report.md"
    return matches[0]


def section(text: str, title: str) -> str:
    """The body of the ``## title`` section of report.md."""
    assert f"\n## {title}\n" in text, f"no section {title!r} in report.md"
    return text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def spread_cell(cell: str) -> tuple[str, tuple[str, str] | None, str, str]:
    """A tracked cell 'median [p5–p95] (k/R not settled…)': (median, (p5, p95) or None, the marks
    before the three, the tail in brackets)."""
    num = r"([≥≤]?)([^\s–\[\]()]+)"
    m = re.fullmatch(num + r"(?: \[" + num + "–" + num + r"\])?(?: \((.*)\))?", cell)
    assert m, cell
    g = m.groups()
    return g[1], ((g[3], g[5]) if g[3] is not None else None), g[0] + (g[2] or "") + (g[4] or ""), g[6] or ""


def same_spread(cell: str, value, interval, scale: float) -> str:
    """A tracked cell against its median and [p5, p95] in results.json; returns its tail."""
    med, rng, _, tail = spread_cell(cell)
    same(med, value, scale)
    if value is not None:
        assert rng is not None, cell
        same(rng[0], interval[0], scale)
        same(rng[1], interval[1], scale)
    return tail


def check_longest(md: str, table: dict) -> None:
    """The longest-move table of ``md`` (one section) against one controller's json rows."""
    head, body = table_with(md, "calculated t_f [ms]")
    assert [r[0] for r in body] == list(table)
    checked = 0
    for row in body:
        rec = table[row[0]]
        for h, cell in zip(head, row):
            if h in LONGEST:
                key, scale = LONGEST[h]
                if key in (rec.get("spread") or {}):
                    tail = same_spread(cell, rec[key], rec["spread"][key], scale)
                    if key == "tf_actual_s":   # the draws that did not settle are said, never dropped
                        assert tail == ("" if rec["settled"] else
                                        f"{rec['draws'] - rec['settled_draws']}/{rec['draws']} not settled"), cell
                else:
                    same(cell, rec[key], scale)
                checked += 1
    assert checked >= len(LONGEST)


def check_kappa(md: str, kappa: dict) -> None:
    head, body = table_with(md, "κ_t planned [-]")
    assert [r[0] for r in body] == list(kappa)
    for row in body:
        for h, cell in zip(head, row):
            if h in KAPPA:
                key, interval = KAPPA[h]
                e = kappa[row[0]]
                if interval is None:
                    same(cell, e[key], 1.0)
                else:
                    same_spread(cell, e[key], e[interval], 1.0)
        e = kappa[row[0]]
        kinds = e["kappa_t_kinds"]
        assert row[head.index("κ_t draws exact/lower/upper/undefined")] == \
            f"{kinds['exact']}/{kinds['lower']}/{kinds['upper']}/{kinds['undefined']}"
        assert sum(kinds.values()) == e["draws"]


def check_moves(md: str, header: str, tracking: dict, names: list) -> None:
    head, body = table_with(md, header)
    for i, row in enumerate(body):
        for n, name in enumerate(names):
            m, cell = tracking[name][i], row[1 + n]
            tail = same_spread(cell, m["settling_time_s"], m["spread"]["settling_time_s"], 1e3)
            assert tail == ("" if m["settled"] else f"{m['draws'] - m['settled_draws']}/{m['draws']} not settled, "
                                                     f"{m['stuck_draws']} stuck"), (name, i)


def same(cell: str, value, scale: float) -> None:
    if value is None:
        assert cell in ("n/a", "not settled", "failed")
    else:
        assert float(cell) == pytest.approx(value * scale, rel=6e-4, abs=1e-12), (cell, value)


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def numbers(obj) -> list[float]:
    if isinstance(obj, dict):
        return [v for x in obj.values() for v in numbers(x)]
    if isinstance(obj, list):
        return [v for x in obj for v in numbers(x)]
    if isinstance(obj, (int, float)) and not isinstance(obj, bool):
        return [float(obj)]
    return []


# --------------------------------------------------------------------------- issue 13: order, headline, claims
def h2_md(md: str) -> list[str]:
    return [line[3:] for line in md.splitlines() if line.startswith("## ")]


def made_up(results: dict) -> dict:
    return json.loads(json.dumps(results))   # a copy to change
