"""Plots of the closed loop: the belief over receptacles before each search, and the location GMM
seen from above over the kitchen's receptacles."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def belief_plot(path: str | Path, result: dict, title: str = "") -> Path:
    """One bar chart per search step: the belief over receptacles before it, the chosen one in red."""
    plt = _plt()
    steps = result.get("steps", [])
    n = max(1, len(steps))
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.9 * n + 0.6), dpi=100, squeeze=False)
    for ax, st in zip(axes[:, 0], steps):
        ids = list(st["belief"])
        p = [st["belief"][i] for i in ids]
        colors = ["tab:red" if i in st["seen"] else "tab:blue" for i in ids]
        ax.bar(range(len(ids)), p, color=colors)
        for j, i in enumerate(ids):  # mark what was opened, however small its bar
            if i in st["seen"]:
                ax.plot([j], [min(p[j] + 0.08, 0.95)], "v", color="tab:red", ms=6)
        ax.set_xticks(range(len(ids)))
        ax.set_xticklabels(ids, rotation=35, ha="right", fontsize=7)
        ax.set_ylim(0, 1)
        ax.set_ylabel("p", fontsize=8)
        outcome = "found" if st["found"] else ("could not open" if st["opened"] is False else "miss")
        ax.set_title(f"before opening {st['chosen']}: {outcome}", fontsize=9)
    if not steps:
        axes[0, 0].text(0.5, 0.5, "no search steps", ha="center")
    fig.suptitle(title or f"{result.get('policy')}: belief over receptacles before each search", fontsize=10)
    return save_figure(fig, path)


def _outline(box) -> np.ndarray:
    h = np.asarray(box.half_extents)
    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1], [1, 1]], float) * h[:2]
    R = np.asarray(box.rotation)[:2, :2]
    return corners @ R.T + np.asarray(box.center)[:2]


def gmm_topdown_plot(path: str | Path, store, labels: Sequence[str], boxes: Sequence,
                     extent: tuple[float, float, float, float], title: str = "") -> Path:
    """The location GMM of each label from above: density contours (marginal over height), the
    sightings as dots, the receptacle outlines with their ids; `extent` (x0, x1, y0, y1): the floor
    drawn (a kitchen's room, a home's rooms)."""
    from memory.gmm import LocationGMM

    plt = _plt()
    x0, x1, y0, y1 = extent
    fig, ax = plt.subplots(figsize=(7.5, 6.5), dpi=110)
    for b in boxes:
        o = _outline(b)
        ax.plot(o[:, 0], o[:, 1], color="0.5", lw=0.8)
        ax.text(float(b.center[0]), float(b.center[1]), str(b.id), fontsize=6, color="0.35", ha="center", va="center")
    xs, ys = np.meshgrid(np.linspace(x0, x1, 160), np.linspace(y0, y1, 160))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, lab in enumerate(labels):
        xyz, _, rids = store.positions(lab)
        if len(xyz) == 0:
            continue
        c = colors[k % len(colors)]
        ax.scatter(xyz[:, 0], xyz[:, 1], s=10, color=c, label=f"{lab} ({len(xyz)} sightings)", zorder=4)
        gmm = LocationGMM(max_components=6).fit(xyz, receptacles=boxes, receptacle_ids=rids)
        dens = np.zeros(xs.shape)
        for w, m, cov in zip(gmm.weights_, gmm.means_, gmm.covariances_):
            S = np.asarray(cov)[:2, :2]
            d = np.stack([xs - m[0], ys - m[1]], -1)
            inv = np.linalg.inv(S)
            dens += w * np.exp(-0.5 * np.einsum("...i,ij,...j->...", d, inv, d)) / (2 * np.pi * np.sqrt(np.linalg.det(S)))
        if dens.max() > 0:
            ax.contour(xs, ys, dens, levels=np.linspace(0.1, 0.9, 5) * dens.max(), colors=[c], linewidths=0.8)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(title or "location GMM from memory (top-down)", fontsize=10)
    return save_figure(fig, path)


def save_figure(fig, path, dpi: int | None = None) -> Path:
    """Lay out, write (making the folder) and close a figure."""
    plt = _plt()
    fig.tight_layout()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def suite_plot(path: str | Path, summary: dict) -> Path:
    """Receptacles opened per policy, with 95% intervals: all objects, then each object; beside it each
    policy's success within a budget of simulated time (the summary's `efficiency`)."""
    plt = _plt()
    policies = list(summary["policies"])
    groups = [("all", summary["policies"])] + [(o, v) for o, v in summary["by_object"].items()]
    eff = summary.get("efficiency") or {}
    width_in = max(6.0, 0.9 * len(groups) * max(1, len(policies)) / 2)
    if eff.get("policies"):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(width_in + 4.0, 3.6), dpi=100,
                                      gridspec_kw={"width_ratios": [width_in, 4.0]})
        for pol, e in eff["policies"].items():
            ax2.step(eff["budgets_s"], e["success_within"], where="post", label=f"{pol} (AUC {e['auc']['mean']:.2f})")
        ax2.set_xlabel("budget, simulated s")
        ax2.set_ylabel("success within the budget")
        ax2.set_ylim(0, 1.02)
        ax2.legend(fontsize=7)
    else:
        fig, ax = plt.subplots(figsize=(width_in, 3.6), dpi=100)
    width = 0.8 / max(1, len(policies))
    for k, pol in enumerate(policies):
        xs, ms, lo, hi = [], [], [], []
        for g, (_, stats) in enumerate(groups):
            s = stats.get(pol, {}).get("mean_opened")
            if s and s["mean"] is not None:
                xs.append(g + (k - (len(policies) - 1) / 2) * width)
                ms.append(s["mean"])
                lo.append(s["mean"] - s["ci95"][0])
                hi.append(s["ci95"][1] - s["mean"])
        ax.bar(xs, ms, width, yerr=[lo, hi], capsize=2, label=pol)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([g for g, _ in groups], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("receptacles opened (mean, 95% CI)")
    ax.set_title(f"{summary['suite'].get('name', 'suite')}: layouts {summary['suite']['layouts'][0]}-"
                 f"{summary['suite']['layouts'][-1]}, relevancy {summary['suite']['relevancy']}", fontsize=9)
    ax.legend(fontsize=8, ncol=len(policies))

    return save_figure(fig, path)


def _home_search(ax, layout, recs: dict, order: Sequence[str], path: Sequence, truth: str | None,
                 fontsize: float = 5) -> None:
    """One search drawn on a home's plan (tasks.snapshot.draw_plan): the base's path (blue, a dot
    where it started), the receptacles searched numbered in order (red), the one that held the object
    (gold star)."""
    from tasks.snapshot import draw_plan

    draw_plan(ax, layout, list(recs.values()), labels=False, fontsize=fontsize)
    xy = np.asarray(path, float).reshape(-1, 2)
    if len(xy):
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1.1, alpha=0.8, zorder=4)
        ax.scatter(xy[:1, 0], xy[:1, 1], s=18, color="tab:blue", zorder=5)
    for k, rid in enumerate(order):
        if rid in recs:
            c = np.asarray(recs[rid].box.center)[:2]
            ax.scatter([c[0]], [c[1]], s=60, color="tab:red", zorder=6)
            ax.text(c[0], c[1], str(k + 1), color="white", fontsize=fontsize, ha="center", va="center", zorder=7)
    if truth in recs:
        c = np.asarray(recs[truth].box.center)[:2]
        ax.scatter([c[0]], [c[1]], marker="*", s=110, color="gold", edgecolor="k", lw=0.5, zorder=8)
    lo, hi = layout.bounds()[:2, :2]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def home_paths_plot(path: str | Path, layout_seed: int, episodes: Sequence[dict]) -> Path:
    """A home suite's searches in one home (`eval closed-loop` records of `layout_seed` with their
    `path`): one panel per (object, policy) on the home's plan, the path the robot drove, the
    receptacles it searched in order, the one that held the object."""
    from tasks.scenes import scene_layout, scene_receptacles

    plt = _plt()
    layout = scene_layout("home", int(layout_seed))
    recs = {r.id: r for r in scene_receptacles("home", int(layout_seed))}
    objects = list(dict.fromkeys(e["query"] for e in episodes))
    policies = list(dict.fromkeys(e["policy"] for e in episodes))
    lo, hi = layout.bounds()[:2, :2]
    aspect = float((hi - lo)[1] / (hi - lo)[0])
    w = 2.2
    fig, axes = plt.subplots(len(objects), len(policies), figsize=(w * len(policies), w * aspect * len(objects) + 0.4),
                             dpi=90, squeeze=False)
    by = {(e["query"], e["policy"]): e for e in episodes}
    for i, q in enumerate(objects):
        for j, pol in enumerate(policies):
            ax = axes[i, j]
            e = by.get((q, pol))
            if e is None or e.get("skipped"):
                ax.axis("off")
                continue
            _home_search(ax, layout, recs, e.get("order") or [], e.get("path") or [], e.get("truth"))
            mark = "found" if e.get("correct") else "not found"
            ax.set_title(f"{q} · {pol}: {mark}, {e.get('sim_s', 0):.0f} s", fontsize=7)
    fig.suptitle(f"home {layout_seed}: the robot's path per search (blue), searched in order (red), truth (star)",
                 fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def search_map_plot(path: str | Path, result: dict, title: str = "") -> Path:
    """An episode from above: the kitchen's units and receptacles with their ids (the ones the CLI
    takes), the receptacles searched numbered in order and joined, where the object really was (star)
    and where it was detected (cross), both in the memory frame (every receptacle closed). A home's
    (`scene` "home"): its plan, rooms and doorways, with the path the robot drove."""
    if result.get("scene") == "home":
        from tasks.scenes import scene_layout, scene_receptacles

        plt = _plt()
        layout = scene_layout("home", int(result["layout_seed"]))
        recs = {r.id: r for r in scene_receptacles("home", int(result["layout_seed"]))}
        lo, hi = layout.bounds()[:2, :2]
        fig, ax = plt.subplots(figsize=(8.0, 8.0 * float((hi - lo)[1] / (hi - lo)[0])), dpi=100)
        _home_search(ax, layout, recs, [s["chosen"] for s in result.get("steps", [])], result.get("path") or [],
                     (result.get("truth") or {}).get("receptacle"), fontsize=7)
        ax.set_title(title or f"home {result['layout_seed']}: path and search order ({result.get('policy')})",
                     fontsize=10)
        return save_figure(fig, path)
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    plt = _plt()
    layout = generate_layout(int(result["layout_seed"]))
    recs = {r.id: r for r in layout_receptacles(layout)}
    lx, ly = layout.room
    fig, ax = plt.subplots(figsize=(7.0, 7.0 * ly / lx), dpi=100)
    for corners, _ in layout.footprints():
        ax.fill(*np.vstack([corners, corners[:1]]).T, color="0.88", zorder=1)
    steps = result.get("steps", [])
    searched = {s["chosen"] for s in steps}
    labels: list[tuple[np.ndarray, list[str]]] = []  # stacked drawers and shelves share one place
    for rid, r in recs.items():
        o = _outline(r.box)
        ax.plot(o[:, 0], o[:, 1], color="0.45" if rid not in searched else "tab:red", lw=0.8, zorder=2,
                ls="-" if r.articulated else ":")
        c = np.asarray(r.box.center)[:2]
        near = next((lab for lab in labels if np.linalg.norm(lab[0] - c) < 0.2), None)
        if near is None:
            labels.append((c, [rid]))
        else:
            near[1].append(rid)
    for c, ids in labels:
        ax.text(float(c[0]) - 0.32, float(c[1]), "\n".join(ids), fontsize=6, color="0.25", ha="right", va="center",
                zorder=3)
    pts = [np.asarray(recs[s["chosen"]].box.center)[:2] for s in steps if s["chosen"] in recs]
    if pts:
        xy = np.array(pts)
        for k in range(1, len(xy)):  # a second search at the same place sits beside the first
            n_before = sum(np.linalg.norm(xy[j] - xy[k]) < 0.1 for j in range(k))
            xy[k, 1] += 0.14 * n_before
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:red", lw=1.2, alpha=0.6, zorder=4)
        for k, (x, y) in enumerate(xy):
            ax.scatter([x], [y], s=160, color="tab:red", zorder=5)
            ax.text(x, y, str(k + 1), color="white", fontsize=8, ha="center", va="center", weight="bold", zorder=6)
    truth = (result.get("truth") or {}).get("position")
    if truth:
        ax.scatter([truth[0]], [truth[1]], marker="*", s=180, color="gold", edgecolor="k", zorder=7,
                   label=f"{result.get('target', 'object')}: truth ({result['truth'].get('receptacle')})")
    if result.get("position"):
        p = result["position"]
        ax.scatter([p[0]], [p[1]], marker="x", s=80, color="k", zorder=8,
                   label=f"detected ({result.get('receptacle')})")
    ax.set_xlim(-lx / 2, lx / 2)
    ax.set_ylim(-ly / 2, ly / 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if truth or result.get("position"):
        ax.legend(fontsize=7, loc="lower left")
    ax.set_title(title or f"layout {result['layout_seed']}: search order ({result.get('policy')})", fontsize=10)
    return save_figure(fig, path)
