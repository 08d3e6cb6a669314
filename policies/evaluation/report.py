"""A run report people look at: one self-contained `report.html` beside a run's outputs (`find`,
`demo`, `eval closed-loop`, `eval search`). It holds the video, the belief before each search as bars,
the kitchen from above with the search order, and the run's tables. Everything is inlined (images
and video as base64 data URIs, CSS in the page, no script), so the file opens anywhere, offline.

`write_report(path, run)` takes the run's JSON as the command wrote it; what kind of run it is
follows from its keys. Files the JSON names (a video, plots) are inlined when they exist.
"""
from __future__ import annotations

import base64
import html
import json
import tempfile
from pathlib import Path
from typing import Callable, Sequence

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 24px auto; max-width: 1100px;
       color: #222; background: #fafafa; }
h1 { font-size: 22px; } h2 { font-size: 18px; border-bottom: 1px solid #ccc; padding-bottom: 4px; margin-top: 28px; }
h3 { font-size: 15px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; background: #fff; display: block;
        overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #ddd; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
img, video { max-width: 100%; border: 1px solid #ccc; background: #fff; }
.strip { display: flex; flex-wrap: wrap; gap: 6px; } .strip figure { margin: 0; width: 260px; font-size: 12px; }
.ok { color: #1a7f37; font-weight: 600; } .bad { color: #b42318; font-weight: 600; }
.note { color: #666; font-size: 13px; }
"""


# ------------------------------------------------------------------------------------ html pieces
def _esc(x) -> str:
    return html.escape(str(x))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v):
        return "[" + ", ".join(_fmt(float(x)) for x in v) + "]"
    if isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v):
        return ", ".join(v)
    if isinstance(v, dict) and "mean" in v:  # a statistic: mean [95% interval]
        ci = v.get("ci95")
        m = "–" if v["mean"] is None else _fmt(float(v["mean"]))
        return m + (f" [{_fmt(float(ci[0]))}, {_fmt(float(ci[1]))}]" if ci and ci[0] is not None else "")
    if v is None:
        return "–"
    return str(v)


def table(rows: Sequence[dict], columns: Sequence[str] | None = None, limit: int = 500) -> str:
    """An HTML table of `rows` (dicts), the columns in order of first appearance unless given."""
    if not rows:
        return '<p class="note">(none)</p>'
    cols = list(columns) if columns else list(dict.fromkeys(k for r in rows for k in r))
    head = "".join(f"<th>{_esc(c)}</th>" for c in cols)
    body = []
    for r in rows[:limit]:
        cells = []
        for c in cols:
            v = r.get(c)
            cls = ' class="num"' if isinstance(v, (int, float)) and not isinstance(v, bool) else ""
            cells.append(f"<td{cls}>{_esc(_fmt(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    more = f'<p class="note">{len(rows) - limit} more rows in the JSON</p>' if len(rows) > limit else ""
    return f"<table><tr>{head}</tr>{''.join(body)}</table>{more}"


def kv_table(d: dict) -> str:
    return "<table>" + "".join(f"<tr><th>{_esc(k)}</th><td>{_esc(_fmt(v))}</td></tr>" for k, v in d.items()) + "</table>"


def data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def img(path_or_bytes, alt: str = "") -> str:
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    return f'<img alt="{_esc(alt)}" src="{data_uri(data, "image/png")}">'


def plot_png(draw: Callable[[Path], Path]) -> bytes:
    """The PNG bytes of a plot function that writes to a path (plots.* take a path)."""
    with tempfile.TemporaryDirectory() as d:
        return Path(draw(Path(d) / "plot.png")).read_bytes()


def _existing(p) -> Path | None:
    return Path(p) if p and Path(p).is_file() else None


# ------------------------------------------------------------------------------------ video
def video_html(path: str | Path, frames: int = 6) -> str:
    """The MP4 inlined as a <video>, and a strip of stills from it (for a browser without H.264)."""
    p = Path(path)
    out = [f'<video controls muted preload="metadata" width="640" src="{data_uri(p.read_bytes(), "video/mp4")}">'
           "</video>"]
    stills = video_stills(p, frames)
    if stills:
        out.append('<div class="strip">' + "".join(
            f'<figure>{img(png, f"frame {i}")}<figcaption>frame {i}</figcaption></figure>' for i, png in stills)
            + "</div>")
    return "\n".join(out)


def video_stills(path: Path, n: int) -> list[tuple[int, bytes]]:
    """`n` evenly spaced frames of a video as PNG bytes (none if the video cannot be read)."""
    import io

    import imageio.v2 as imageio
    from PIL import Image

    out = []
    try:  # streamed: a long video is not held in memory
        with imageio.get_reader(path) as reader:
            count = reader.count_frames()
            idx = {round(k * (count - 1) / max(1, n - 1)) for k in range(n)} if count else set()
            for i, frame in enumerate(reader):
                if i in idx:
                    im = Image.fromarray(frame).convert("RGB")
                    im.thumbnail((320, 240))
                    buf = io.BytesIO()
                    im.save(buf, format="PNG")
                    out.append((i, buf.getvalue()))
    except Exception:  # noqa: BLE001  (a report without stills is still a report)
        return []
    return out


# ------------------------------------------------------------------------------------ sections
def episode_section(res: dict, heading: str | None = None) -> str:
    """One search episode: outcome, positions (memory frame), video, belief bars, map, steps."""
    from policies.evaluation.plots import belief_plot, search_map_plot

    ok = res.get("found")
    parts = [f"<h2>{_esc(heading or (res.get('query', '') + ' · ' + str(res.get('policy', ''))))}</h2>",
             f'<p class="{"ok" if ok else "bad"}">{_esc(res.get("reason", ""))}</p>']
    truth = res.get("truth") or {}
    summary = {"query": res.get("query"), "policy": res.get("policy"), "found": res.get("found"),
               "receptacle (detected)": res.get("receptacle"), "receptacle (truth)": truth.get("receptacle"),
               "correct": res.get("correct"), "position (detected, memory frame)": res.get("position"),
               "position (truth, memory frame)": truth.get("position"), "seen at (drawer open)": res.get("seen_at"),
               "opened": res.get("opened"), "searched": res.get("searched"),
               "skill failures": res.get("skill_failures"), "sim seconds": res.get("sim_seconds"),
               "wall seconds": res.get("wall_seconds"), "memory sightings of the target": res.get("memory_sightings"),
               "episode seed": res.get("seed"), "layout seed": res.get("layout_seed")}
    fc = res.get("follow_camera")
    if fc:
        for what, key in (("robot", "follow_camera_robot_visible_fraction"),
                          ("receptacle searched", "follow_camera_receptacle_visible_fraction")):
            x = fc.get(key)
            summary[f"{what} in view (follow camera)"] = (None if x is None else
                                                         f"{100 * x:.1f}% of {fc.get('frames')} frames")
    parts.append(kv_table(summary))
    v = _existing(res.get("video"))
    if v is not None:
        parts += ["<h3>Video (follow camera, head view inset)</h3>", video_html(v)]
    if res.get("steps"):
        parts += ["<h3>Belief before each search</h3>",
                  img(plot_png(lambda p: belief_plot(p, res)), "belief per step")]
        if res.get("layout_seed") is not None:
            parts += [f"<h3>The {'home' if res.get('scene') == 'home' else 'kitchen'} from above: search order</h3>",
                      img(plot_png(lambda p: search_map_plot(p, res)), "search order")]
        rows = [{"step": k + 1, "chosen": s["chosen"], "belief": s["belief"].get(s["chosen"]),
                 "opened": s.get("opened"), "views": s.get("views"), "found": s.get("found"),
                 "detected in": (s.get("detection") or {}).get("receptacle"),
                 "others seen": ", ".join(o["label"] for o in s.get("others", [])),
                 "sim time (s)": s.get("sim_time"), "wall (s)": s.get("wall_s")}
                for k, s in enumerate(res["steps"])]
        parts += ["<h3>Steps</h3>", table(rows)]
    return "\n".join(parts)


def demo_sections(run: dict, episodes: dict[str, dict]) -> str:
    parts = ["<h2>Summary</h2>", kv_table({k: run.get(k) for k in ("query", "seed", "layout_seed", "relevancy",
                                                                     "prior", "wall_s")})]
    rows = [{"policy": pol, **{k: e.get(k) for k in ("found", "receptacle", "opened", "searched", "skill_failures",
                                                      "sim_seconds", "wall_seconds")},
             "order": " → ".join(e.get("order", []))} for pol, e in run.get("episodes", {}).items()]
    parts.append(table(rows))
    if run.get("days"):
        parts += ["<h2>Days of habits (the memory)</h2>",
                  table([{k: d.get(k) for k in ("day", "seed", "views", "skill_failures", "wall_seconds")}
                         | {"seen": ", ".join(f"{a} in {b}" for a, b in (d.get("sightings") or {}).items())}
                         for d in run["days"]])]
    gmm = _existing((run.get("plots") or {}).get("gmm_topdown"))
    if gmm:
        parts += [img(gmm, "location GMMs")]
    for pol, res in episodes.items():
        parts.append(episode_section(res, f"find with {pol}"))
    return "\n".join(parts)


def _stat_rows(stats: dict[str, dict], key: str) -> list[dict]:
    return [{key: name, **{k: v for k, v in s.items() if isinstance(v, (dict, int, float)) and not isinstance(v, bool)}}
            for name, s in stats.items()]


def closed_loop_sections(run: dict, plot: Path | None = None) -> str:
    parts = ["<h2>Suite</h2>", kv_table(run.get("suite", {})),
             f'<p class="note">{_esc(run.get("success", ""))}; wall {_esc(run.get("wall_s"))} s, '
             f'{_esc(run.get("workers"))} workers, {_esc(run.get("skipped", 0))} episodes skipped</p>']
    if plot:
        parts.append(img(plot, "suite plot"))
    parts += ["<h2>Per policy (mean [95% interval])</h2>", table(_stat_rows(run.get("policies", {}), "policy"))]
    if run.get("paired"):
        parts += ["<h2>Paired differences</h2>", table(_stat_rows(run["paired"], "pair"))]
    eff = run.get("efficiency") or {}
    if eff.get("policies"):
        rows = [{"policy": pol, "auc": e["auc"], **{f"≤ {b:.0f} s": v for b, v in
                                                   list(zip(eff["budgets_s"], e["success_within"]))[4::4]}}
                for pol, e in eff["policies"].items()]
        parts += [f"<h2>Success within a budget of simulated time (horizon {eff['horizon_s']:.0f} s)</h2>", table(rows)]
    for what in ("by_object", "by_kind"):
        groups = run.get(what) or {}
        if groups:
            rows = [{"group": g, "policy": pol, **{k: v for k, v in s.items() if isinstance(v, (dict, int))}}
                    for g, per in groups.items() for pol, s in per.items()]
            parts += [f"<h2>{_esc(what.replace('_', ' '))}</h2>", table(rows)]
    eps = run.get("episodes") or []
    if eps:
        rows = [{**{k: e.get(k) for k in ("layout", "object", "seed", "policy", "truth", "found", "correct",
                                           "receptacle", "opened", "searched", "skill_failures", "sim_s", "wall_s")},
                 "order": " → ".join(e.get("order") or [])} for e in eps]
        parts += ["<h2>Episodes</h2>", table(rows)]
    if (run.get("suite") or {}).get("scene") == "home":
        parts += home_sections(eps)
    return "\n".join(parts)


def home_sections(episodes: Sequence[dict]) -> list[str]:
    """A home suite's searches on each home's plan: per home (and episode seed), a panel per object
    and policy with the path the robot drove (policies.evaluation.plots.home_paths_plot)."""
    from policies.evaluation.plots import home_paths_plot

    parts = ["<h2>The homes from above: the robot's path per search</h2>"]
    keys = sorted({(e["layout"], e["seed"]) for e in episodes if e.get("path") is not None})
    for lay, seed in keys:
        mine = [e for e in episodes if e["layout"] == lay and e["seed"] == seed and e.get("day") in (None, 1)]
        parts += [f"<h3>Home {_esc(lay)}, episode seed {_esc(seed)}</h3>",
                  img(plot_png(lambda p, m=mine, lay=lay: home_paths_plot(p, lay, m)), f"home {lay} paths")]
    return parts


def search_sections(run: dict) -> str:
    parts = ["<h2>Configuration</h2>",
             kv_table({k: v for k, v in (run.get("config") or {}).items() if k != "habits"})]
    for p in run.get("plots") or []:
        if _existing(p):
            parts.append(img(p, Path(p).stem))
    rows = [{k: r.get(k) for k in ("distribution", "policy", "train_size", "repeats", "first_try_success",
                                   "expected_checks", "expected_distance", "expected_time_s", "found_rate")}
            for r in run.get("results") or []]
    parts += ["<h2>Results</h2>", table(rows)]
    pts = [{"distribution": p.get("distribution"), "train_size": p.get("train_size"), "repeats": p.get("repeats"),
            **{f"gap to ideal: {pol}": g for pol, g in (p.get("gap_to_ideal") or {}).items()}}
           for p in run.get("points") or []]
    if pts:
        parts += ["<h2>Gap to the ideal policy</h2>", table(pts)]
    if run.get("timing"):
        parts += ["<h2>Timing</h2>", kv_table({k: json.dumps(v) if isinstance(v, dict) else v
                                              for k, v in run["timing"].items()})]
    return "\n".join(parts)


# ------------------------------------------------------------------------------------ the page
def kind_of(run: dict) -> str:
    """"find", "demo", "closed-loop" or "search", from the JSON's keys."""
    if "steps" in run:
        return "find"
    if "suite" in run and "policies" in run:
        return "closed-loop"
    if "results" in run and "config" in run:
        return "search"
    if "episodes" in run and "days" in run:
        return "demo"
    raise ValueError("not a run JSON this report knows (find, demo, eval closed-loop, eval search): "
                     f"keys {', '.join(list(run)[:8])}")


def write_report(path: str | Path, run: dict, *, episodes: dict[str, dict] | None = None,
                 plot: str | Path | None = None, title: str | None = None) -> Path:
    """Write `report.html` for `run` (a command's JSON) at `path`. `episodes`: a demo's per-policy
    find results; `plot`: an extra image to inline (eval closed-loop's suite plot)."""
    kind = kind_of(run)
    if kind == "find":
        body = episode_section(run, "Result")
        title = title or f"hideseek find: {run.get('query')} ({run.get('policy')})"
    elif kind == "demo":
        body = demo_sections(run, episodes or {})
        title = title or f"hideseek demo: {run.get('query')}"
    elif kind == "closed-loop":
        body = closed_loop_sections(run, _existing(plot))
        title = title or f"hideseek eval closed-loop: {run.get('suite', {}).get('name', 'suite')}"
    else:
        body = search_sections(run)
        title = title or "hideseek eval search"
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<link rel=\"icon\" href=\"data:,\"><title>{_esc(title)}</title><style>{CSS}</style></head>\n"
            f"<body><h1>{_esc(title)}</h1>\n{body}\n"
            '<p class="note">Written by hideseek from the run\'s JSON; self-contained (no network).</p>'
            "</body></html>\n")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(page, encoding="utf-8")
    return p


def report_beside(output: str | Path | None, run: dict, name: str = "report.html", **kwargs) -> Path | None:
    """The report `name` in the folder of a run's output file (its JSON or video), or in `output` if
    it is a folder; None without one. The run's results are already written: a report that cannot be made
    is a warning on stderr, not a failed command."""
    import sys

    if not output:
        return None
    path = (Path(output) if Path(output).is_dir() else Path(output).parent) / name
    try:
        write_report(path, run, **kwargs)
    except Exception as e:  # noqa: BLE001
        print(f"hideseek: warning: no report ({type(e).__name__}: {e})", file=sys.stderr)
        return None
    print(f"wrote {path}", file=sys.stderr)
    return path
