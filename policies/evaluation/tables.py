"""Markdown tables from the JSON that runs write, so that the numbers in docs/ are produced, not
typed: `hideseek eval table SUMMARY.json ... --out docs/results.md`."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence


def _ci(s: dict | None, digits: int = 2, pct: bool = False) -> str:
    if not s or s.get("mean") is None:
        return "–"
    k = 100.0 if pct else 1.0
    lo, hi = s["ci95"]
    unit = "%" if pct else ""
    return f"{k * s['mean']:.{digits}f}{unit} [{k * lo:.{digits}f}, {k * hi:.{digits}f}]"


def suite_tables(summary: dict, source: str = "") -> str:
    """The policy table, the paired differences and the per-object table of one suite summary."""
    suite = summary["suite"]
    lay = suite["layouts"]
    head = (f"### {suite.get('name', 'suite')}: relevancy `{suite['relevancy']}`, layouts {lay[0]}-{lay[-1]} "
            f"({len(lay)}), {len(suite['objects'])} objects x {suite['episodes']} episodes, "
            f"{suite['train_days']} training days\n\n")
    if source:
        head += f"From `{source}` ({summary.get('workers', '?')} workers, {summary.get('wall_s', '?')} s wall).\n\n"
    rows = ["| policy | episodes | success | wrong found | opened | searched | sim s | wall s | skill failures |",
            "|---|---|---|---|---|---|---|---|---|"]
    for p, s in summary["policies"].items():
        rows.append(f"| {p} | {s['episodes']} | {_ci(s['success_rate'], 1, True)} | {_ci(s['wrong_found_rate'], 1, True)} "
                    f"| {_ci(s['mean_opened'])} | {_ci(s['mean_searched'])} | {_ci(s['mean_sim_s'], 0)} "
                    f"| {_ci(s['mean_wall_s'], 1)} | {s['skill_failures']} |")
    out = head + "\n".join(rows) + "\n"
    if summary.get("paired"):
        out += "\nPaired differences (same episodes):\n\n| a − b | episodes | opened | success |\n|---|---|---|---|\n"
        for k, d in summary["paired"].items():
            out += f"| {k} | {d['episodes']} | {_ci(d['mean_opened'])} | {_ci(d['success_rate'], 1, True)} |\n"
    pols = list(summary["policies"])
    out += "\nPer object, success / mean opened:\n\n| object | " + " | ".join(pols) + " |\n|---|" + "---|" * len(pols) + "\n"
    for obj, per in summary.get("by_object", {}).items():
        cells = []
        for p in pols:
            s = per.get(p)
            cells.append("–" if not s else f"{100 * s['success_rate']['mean']:.0f}% / {s['mean_opened']['mean']:.2f}")
        out += f"| {obj} | " + " | ".join(cells) + " |\n"
    return out


def tables(paths: Sequence[str | Path]) -> str:
    """Tables for several summaries, one section each."""
    parts = []
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise FileNotFoundError(f"summary not found: {p}")
        try:
            summary = json.loads(p.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{p} is not valid JSON: {e}") from None
        if "suite" not in summary or "policies" not in summary:
            raise ValueError(f"{p} is not an `eval closed-loop` summary (no 'suite' and 'policies' keys)")
        parts.append(suite_tables(summary, str(p)))
    return "\n".join(parts)
