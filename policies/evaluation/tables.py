"""Markdown tables from the JSON that runs write, so that the numbers in docs/ are produced, not
typed: `hideseek eval table SUMMARY.json ... --out docs/results.md`."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from memory.jsonfiles import load_json
from policies.evaluation.stats import efficiency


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
        sim = all("mean_sim_s" in d for d in summary["paired"].values())  # summaries from before keep their table
        out += ("\nPaired differences (same episodes):\n\n| a − b | episodes | opened | success |"
                + (" sim s | sim s a / b |\n|---|---|---|---|---|---|\n" if sim else "\n|---|---|---|---|\n"))
        for k, d in summary["paired"].items():
            out += f"| {k} | {d['episodes']} | {_ci(d['mean_opened'])} | {_ci(d['success_rate'], 1, True)} |"
            out += (f" {_ci(d['mean_sim_s'], 0)} | {_ci(d['sim_s_ratio'])} |\n" if sim else "\n")
    eff = summary.get("efficiency") or efficiency(summary.get("episodes", []), list(summary["policies"]))
    if eff.get("policies"):
        out += (f"\nSuccess within a budget of simulated time (horizon {eff['horizon_s']:.0f} s, the longest search), "
                "and the area under that curve over the horizon:\n\n| policy | AUC | "
                + " | ".join(f"≤ {b:.0f} s" for b in eff["budgets_s"][4::4]) + " |\n|---|---|"
                + "---|" * len(eff["budgets_s"][4::4]) + "\n")
        for p, e in eff["policies"].items():
            out += (f"| {p} | {_ci(e['auc'])} | " + " | ".join(f"{100 * v:.0f}%" for v in e["success_within"][4::4])
                    + " |\n")
    pols = list(summary["policies"])
    out += "\nPer object, success / mean opened:\n\n| object | " + " | ".join(pols) + " |\n|---|" + "---|" * len(pols) + "\n"
    for obj, per in summary.get("by_object", {}).items():
        cells = []
        for p in pols:
            s = per.get(p)
            cells.append("–" if not s else f"{100 * s['success_rate']['mean']:.0f}% / {s['mean_opened']['mean']:.2f}")
        out += f"| {obj} | " + " | ".join(cells) + " |\n"
    if summary.get("by_day"):
        out += "\n" + day_tables(summary)
    return out


def day_tables(summary: dict) -> str:
    """A dynamic scenario's days after training: success and opened per policy and day (opened over
    the oracle's in parentheses), then the paired differences per day."""
    sc = summary["suite"].get("scenario", {})
    days = summary["by_day"]
    pols = list(summary["policies"])
    out = (f"Per day after training ({sc.get('kind')}, seed {sc.get('seed')}), success / mean opened [95%] "
           "(× oracle's opened):\n\n| day | " + " | ".join(pols) + " |\n|---|" + "---|" * len(pols) + "\n")
    for d, per in days.items():
        cells = []
        for p in pols:
            s = per["policies"].get(p)
            if not s or s["mean_opened"]["mean"] is None:
                cells.append("–")
                continue
            ratio = per.get("opened_over_oracle", {}).get(p)
            cells.append(f"{100 * s['success_rate']['mean']:.0f}% / {_ci(s['mean_opened'])}"
                         + (f" (×{ratio:.2f})" if ratio is not None and p != "oracle" else ""))
        out += f"| {d} | " + " | ".join(cells) + " |\n"
    pairs = list(next(iter(days.values()))["paired"]) if days else []
    if pairs:
        out += "\nPaired differences per day, opened (a − b) [95%]:\n\n| day | " + " | ".join(pairs) + " |\n|---|" \
            + "---|" * len(pairs) + "\n"
        for d, per in days.items():
            out += f"| {d} | " + " | ".join(_ci(per["paired"][k]["mean_opened"]) for k in pairs) + " |\n"
    return out


def scaling_table(summaries: Sequence[tuple[str, dict]]) -> str:
    """Episodes per hour of the same suite run with different worker counts, and the scaling
    efficiency rate(n) / (n x rate(1)) against the one-worker run (training included in the wall time)."""
    rows = []
    for src, s in summaries:
        n = len([r for r in s["episodes"] if not r.get("skipped")])
        rows.append((int(s.get("workers") or 0), n, float(s["wall_s"]), 3600.0 * n / float(s["wall_s"]), src))
    base = next((r for r in rows if r[0] == 1), None)
    out = ("| workers | episodes | wall s | episodes / hour | scaling efficiency | summary |\n"
           "|---|---|---|---|---|---|\n")
    for w, n, wall, rate, src in sorted(rows):
        eff = f"{rate / (w * base[3]):.2f}" if base and w else "–"
        out += f"| {w} | {n} | {wall:.0f} | {rate:.0f} | {eff} | `{src}` |\n"
    return out


def estimate_table(summary: dict, suite, cores: Sequence[int] = (1, 2, 64)) -> str:
    """What `suite` would take on `cores` workers, from the measured per-day and per-episode wall
    times of `summary` (by policy; a policy the summary lacks at its slowest policy's time): the runner
    trains every layout first (at most one worker per layout), then runs the episodes on all workers;
    no scaling loss is assumed beyond that."""
    import math

    days = [d["wall_seconds"] for lay in summary["training"].values() for d in lay if not d.get("skipped")]
    per_day = sum(days) / max(1, len(days))
    per_ep: dict[str, list[float]] = {}
    for r in summary["episodes"]:
        if not r.get("skipped"):
            per_ep.setdefault(r["policy"], []).append(r["wall_s"])
    mean_ep = {p: sum(v) / len(v) for p, v in per_ep.items()}
    n_lay, n_obj = len(suite.layouts), len(suite.objects)
    ep_s = sum(n_lay * n_obj * suite.episodes * mean_ep.get(p, max(mean_ep.values())) for p in suite.policies)
    unmeasured = [p for p in suite.policies if p not in mean_ep]
    train_s = n_lay * suite.train_days * per_day
    out = (f"Estimate for `{suite.name}` ({n_lay} layouts x {n_obj} objects x {suite.episodes} episodes x "
           f"{len(suite.policies)} policies, {suite.train_days} training days) from the measured {per_day:.0f} s per "
           f"training day and {', '.join(f'{p} {v:.1f} s' for p, v in mean_ep.items())} per episode"
           + (f"; {', '.join(unmeasured)}, not in that run, at the slowest of those" if unmeasured else "") + ":\n\n"
           "| cores | training | episodes | total |\n|---|---|---|---|\n")
    measured = (summary.get("suite") or {}).get("scene", "kitchen")
    if measured != getattr(suite, "scene", "kitchen"):  # a home's days and searches cost more than a kitchen's
        out = (f"**These costs were measured in a {measured}, the suite runs in a {suite.scene}**: give a summary "
               f"of the suite's own scene (a run on a few of its layouts) for its estimate.\n\n") + out
    for c in cores:
        t_train = math.ceil(n_lay / min(c, n_lay)) * suite.train_days * per_day
        t_eps = ep_s / c
        out += f"| {c} | {t_train / 3600:.2f} h | {t_eps / 3600:.2f} h | {(t_train + t_eps) / 3600:.2f} h |\n"
    return out


def load_summary(p: str | Path) -> dict:
    """An `eval closed-loop` summary JSON, or a one-line error naming the file."""
    p = Path(p)
    summary = load_json(p, "summary")
    if "suite" not in summary or "policies" not in summary:
        raise ValueError(f"{p} is not an `eval closed-loop` summary (no 'suite' and 'policies' keys)")
    return summary


def reuse_line(bench_sim: str | Path) -> str:
    """What keeping a built kitchen saves per episode, from `hideseek bench sim --json` output."""
    p = Path(bench_sim)
    r = load_json(p, "bench sim JSON").get("actor_reuse")
    if not r:
        raise ValueError(f"{p} has no 'actor_reuse' (written by `hideseek bench sim --json`)")
    return (f"A worker that keeps its kitchen saves {r['saved_per_episode_s']:.1f} s per episode: a process's "
            f"first kitchen takes {r['first_kitchen_s']:.1f} s (build, reset, first render), the fresh scene of a "
            f"later episode {r['fresh_scene_s_median']:.2f} s (from `{p}`).\n")


def tables(paths: Sequence[str | Path], scaling: bool = False, estimate: str | None = None,
           reuse: str | Path | None = None) -> str:
    """Tables for several summaries, one section each; with `scaling`, one throughput table of them
    all instead (the same suite run with different worker counts), and with `estimate` (a suite),
    what that suite would take, from the first summary's measured costs."""
    if (estimate or reuse) and not scaling:
        raise ValueError("--estimate and --reuse go with --scaling")
    if scaling:
        from policies.evaluation.suite import Suite

        loaded = [(str(p), load_summary(p)) for p in paths]
        text = scaling_table(loaded)
        if estimate:
            text += "\n" + estimate_table(loaded[0][1], Suite.load(estimate))
        if reuse:
            text += "\n" + reuse_line(reuse)
        return text
    parts = []
    for p in paths:
        parts.append(suite_tables(load_summary(p), str(p)))
    return "\n".join(parts)


def backends_table(summaries: Sequence[tuple[str, dict]], ap: dict | None = None) -> str:
    """The same suite under two relevancy backends, the first the reference (groundtruth): per policy
    success, wrong finds and opened with their ratios, the paired difference of opened on the same
    episodes, false sightings of the training days, and per object (with pixel AP from a `bench
    relevancy` JSON when given) success and opened under both."""
    from policies.evaluation.stats import bootstrap_mean, episode_key

    if len(summaries) != 2:
        raise ValueError("--backends compares exactly two summaries: the reference (groundtruth) first")
    (pa, ref), (pb, new) = summaries
    na, nb = ref["suite"]["relevancy"], new["suite"]["relevancy"]
    out = [f"### {new['suite'].get('name', 'suite')}: `{nb}` against `{na}` on the same episodes\n",
           f"From `{pa}` and `{pb}`.\n",
           f"| policy | success {na} | success {nb} | ratio | wrong found {nb} | opened {na} | opened {nb} | ratio "
           f"| opened {nb} − {na} (paired) |", "|---|---|---|---|---|---|---|---|---|"]
    for p in new["policies"]:
        a, b = ref["policies"].get(p), new["policies"][p]
        if a is None:
            continue
        sa, sb = a["success_rate"]["mean"], b["success_rate"]["mean"]
        oa, ob = a["mean_opened"]["mean"], b["mean_opened"]["mean"]
        ra = {episode_key(r): r for r in ref["episodes"] if r["policy"] == p}
        rb = {episode_key(r): r for r in new["episodes"] if r["policy"] == p}
        common = sorted(set(ra) & set(rb), key=str)
        d = bootstrap_mean([rb[k]["opened"] - ra[k]["opened"] for k in common], [k[0] for k in common])
        out.append(f"| {p} | {_ci(a['success_rate'], 1, True)} | {_ci(b['success_rate'], 1, True)} "
                   f"| {sb / sa:.2f} | {_ci(b['wrong_found_rate'], 1, True)} | {_ci(a['mean_opened'])} "
                   f"| {_ci(b['mean_opened'])} | {(ob / oa if oa else float('nan')):.2f} | {_ci(d)} |")
    fs = [(n, s.get("training_sightings")) for n, s in ((na, ref), (nb, new)) if s.get("training_sightings")]
    if fs:
        out.append("\nFalse sightings over the training days (a sighting where the object was not that day):\n")
        out.append("| relevancy | sightings | false | used by memory (evidence ≥ min score) | false among used |")
        out.append("|---|---|---|---|---|")
        for n, t in fs:
            rate = "–" if t["used_false_rate"] is None else f"{100 * t['used_false_rate']:.1f}%"
            m = t["min_score"]
            if isinstance(m, dict) and m:  # one per object: their range, or the one value they share
                lo, hi = min(m.values()), max(m.values())
                m = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g} by object"
            out.append(f"| {n} | {t['sightings']} | {t['false']} | {t['used']} (min {m}) "
                       f"| {t['used_false']} ({rate}) |")
    pols = [p for p in new["policies"] if p in ref["policies"]]
    head = "| object |" + (" AP |" if ap else "") + "".join(f" {p} success {na} / {nb} | {p} opened {na} / {nb} |" for p in pols)
    out += ["\nPer object:\n", head, "|---|" + ("---|" if ap else "") + "---|---|" * len(pols)]
    for obj, per in new.get("by_object", {}).items():
        cells = [obj] + ([f"{ap['per_class'][obj]['ap']:.2f}" if obj in ap.get("per_class", {}) else "–"] if ap else [])
        for p in pols:
            a, b = ref.get("by_object", {}).get(obj, {}).get(p), per.get(p)
            cells.append("–" if not (a and b) else
                         f"{100 * a['success_rate']['mean']:.0f}% / {100 * b['success_rate']['mean']:.0f}%")
            cells.append("–" if not (a and b) else f"{a['mean_opened']['mean']:.2f} / {b['mean_opened']['mean']:.2f}")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def axes_table(runs: Sequence[tuple[str, dict]]) -> str:
    """One row per `bench relevancy --axes` JSON: mean pixel AP with its 95% interval on each
    generalisation axis of the new world (over the categories that showed), the 13 objects' mean and
    the number of categories with all held out, the recolour probe, held-out phrasings, the weakest
    class and receptacle accuracy. Runs made before every category was scored show "–" there."""
    from policies.evaluation.relevancy_bench import AXES

    out = ["| run | weights | layouts | " + " | ".join(f"AP: {a} held out" if a != "layouts" else "AP: layouts held out"
                                                 for a in AXES)
           + " | categories (all) | AP, 13 objects (all) | AP recoloured (− usual) | held-out phrasings (all) "
             "| weakest class (all) | receptacle accuracy |",
           "|---|---|---|" + "---|" * (len(AXES) + 6)]
    for path, run in runs:
        axes = run.get("axes")
        if not axes:
            raise ValueError(f"{path}: no 'axes' (written by `hideseek bench relevancy --world new --axes --json`)")
        cells = [f"{axes[a]['mean_ap']:.3f} [{axes[a]['mean_ap_ci95'][0]:.2f}, {axes[a]['mean_ap_ci95'][1]:.2f}]"
                 for a in AXES]
        r = axes["layouts"]["recolour"]
        worst = min((c["ap"], o) for o, c in axes["all"]["per_class"].items() if c["ap"] is not None)
        lay = run["layout_seeds"]
        weights = ("not recorded" if "weights" not in run else Path(run["weights"]).name if run["weights"] else "shipped")
        every = axes["all"]
        cats = str(every["categories"]) if "categories" in every else "–"
        objs = f"{every['objects']['mean_ap']:.3f}" if "objects" in every else "–"
        out.append(f"| `{path}` | {weights} | {lay[0]}-{lay[1]} | " + " | ".join(cells) + f" | {cats} | {objs}"
                   + f" | {r['mean_ap_recoloured']:.3f} ({r['difference']:+.3f} [{r['difference_ci95'][0]:+.2f}, "
                   f"{r['difference_ci95'][1]:+.2f}]) | {axes['all']['mean_ap_heldout_phrases']:.3f} "
                   f"| {worst[1]} {worst[0]:.2f} | {run['localization']['receptacle_accuracy']:.2f} |")
    return "\n".join(out) + "\n"


def loop_table(runs: Sequence[tuple[str, dict]]) -> str:
    """`bench loop --json` outputs as tables: per run, wall and simulated seconds, the floor and
    wall / floor, then each part's share of the wall time."""
    from policies.evaluation.loop_profile import PARTS

    out = []
    for src, r in runs:
        if "runs" not in r or "bare" not in r:
            raise ValueError(f"{src} is not `bench loop --json` output (no 'runs' and 'bare' keys)")
        world = r.get("world", {}).get("name", "classic")
        solver = r.get("solver_position_iterations")
        world += f" world, {solver} solver iterations" if solver else " world"
        out.append(f"Layout {r['layout_seed']} ({world}), relevancy `{r['relevancy']}`, query `{r['query']}`: "
                   f"a bare control step {r['bare']['step_ms']:.2f} ms, a head render {r['bare']['render_ms']:.0f} ms "
                   f"(from `{src}`).\n")
        out.append("| run | wall s | sim s | control steps | views | floor s | wall / floor | "
                   + " | ".join(PARTS) + " |")
        out.append("|---|---|---|---|---|---|---|" + "---|" * len(PARTS))
        for x in r["runs"]:
            shares = " | ".join(f"{100 * x['parts_share'][p]:.0f}%" for p in PARTS)
            out.append(f"| {x['run']} | {x['wall_s']:.1f} | {x['sim_s']:.0f} | {x['control_steps']} | {x['views']} | "
                       f"{x['floor_s']['total_s']:.1f} | {x['wall_over_floor']:.2f} | {shares} |")
        out.append("")
    return "\n".join(out)
