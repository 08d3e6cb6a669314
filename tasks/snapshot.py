"""A scene snapshot for people: overview render, the head camera's RGB, depth and segmentation, a
top-down plan, and a JSON of receptacles and objects (what `hideseek scene` writes)."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def depth_image(depth: np.ndarray, max_m: float = 5.0) -> np.ndarray:
    """Depth in metres as a colour image (near = warm), invalid (0) pixels black."""
    u8 = np.clip(255 * (1 - depth / max_m), 0, 255).astype(np.uint8)
    img = cv2.applyColorMap(u8, cv2.COLORMAP_TURBO)[..., ::-1]
    img[depth <= 0] = 0
    return img


def segmentation_image(seg: np.ndarray, labels: dict[int, str] | None = None, max_entries: int = 24) -> np.ndarray:
    """Each segment id in its own stable colour; with `labels` (id -> name), a legend beside the image:
    colour -> name for the ids in the picture, largest first (at most `max_entries`)."""
    rng = np.random.default_rng(0)
    palette = rng.integers(40, 255, size=(max(int(seg.max()), max(labels or {0: ""})) + 1, 3), dtype=np.uint8)
    palette[0] = 0
    img = palette[seg]
    if labels is None:
        return img
    ids, counts = np.unique(seg, return_counts=True)
    order = [int(i) for i in ids[np.argsort(-counts)]][:max_entries]
    h = img.shape[0]
    row = max(12, min(20, h // max(1, len(order))))
    legend = np.full((h, 210, 3), 255, np.uint8)
    for k, i in enumerate(order):
        y = 4 + k * row
        if y + row > h:
            break
        legend[y:y + row - 4, 6:6 + row - 4] = palette[i]
        name = labels.get(i, "nothing" if i == 0 else f"id {i}")
        cv2.putText(legend, name[:28], (row + 8, y + row - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (20, 20, 20), 1,
                    cv2.LINE_AA)
    return np.concatenate([img, legend], axis=1)


def plan_image(env, path: Path) -> None:
    """Top-down plan: walls, furniture, receptacle interiors, objects, the robot and its free floor (a
    home's: its rooms and doorways too, receptacles labelled without their room)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u = env.unwrapped
    home = hasattr(u.layout, "rooms")
    lo, hi = (u.layout.bounds()[:, :2] if home else (-np.asarray(u.layout.room) / 2, np.asarray(u.layout.room) / 2))
    lx, ly = hi - lo
    fig, ax = plt.subplots(figsize=(7, 7 * ly / lx) if not home else (9, max(3.0, 9 * ly / lx)))
    draw_plan(ax, u.layout, u.receptacles, u.floorplan)
    for name, g in u.ground_truth().items():
        ax.plot(*g["position"][:2], "o", ms=4, color="tab:red")
        ax.text(g["position"][0], g["position"][1] + 0.04, name, fontsize=6, color="tab:red")
    x, y, yaw = u.robot_pose()
    ax.add_patch(plt.Circle((x, y), 0.28, fill=False, color="tab:blue"))
    ax.arrow(x, y, 0.4 * np.cos(yaw), 0.4 * np.sin(yaw), width=0.02, color="tab:blue")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    what = f"home {u.layout_seed} ({len(u.layout.rooms)} rooms)" if home else f"layout seed {u.layout_seed}"
    ax.set_title(f"{what}: black = articulated receptacles, green = surfaces")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_plan(ax, layout, receptacles, floorplan=None, labels: bool = True, fontsize: float = 6) -> None:
    """The plan of a kitchen or a home on a matplotlib axis: the free floor (grey), the furniture's
    footprints, each receptacle's interior (black: articulated, green: surfaces) labelled with its id
    (stacked ones share a label); a home's rooms (outlined, named) and doorways (orange)."""
    if floorplan is not None:
        fp = floorplan
        ext = [fp.origin[0] - fp.resolution / 2, fp.origin[0] + (fp.free.shape[1] - 0.5) * fp.resolution,
               fp.origin[1] - fp.resolution / 2, fp.origin[1] + (fp.free.shape[0] - 0.5) * fp.resolution]
        ax.imshow(fp.free, origin="lower", extent=ext, cmap="Greys_r", alpha=0.25, vmin=0, vmax=1)
    for corners, uid in layout.footprints():
        ax.fill(*np.vstack([corners, corners[:1]]).T, alpha=0.35, label=None)
    home = hasattr(layout, "rooms")
    if home:
        for room in layout.rooms:
            r = room.rect
            ax.plot([r.x0, r.x1, r.x1, r.x0, r.x0], [r.y0, r.y0, r.y1, r.y1, r.y0], color="0.2", lw=1.4)
            ax.text(r.x0 + 0.1, r.y1 - 0.1, room.name.replace("_", " "), fontsize=fontsize + 2, ha="left", va="top",
                    color="tab:purple", weight="bold")
        for d in layout.doorways:
            g = d.gap()
            ax.fill([g.x0, g.x1, g.x1, g.x0], [g.y0, g.y0, g.y1, g.y1], color="tab:orange", lw=0)
    places: list[tuple[np.ndarray, list[str]]] = []  # the ids the CLI takes; stacked ones share a place
    for r in receptacles:
        c = r.box.corners()[[0, 2, 6, 4, 0], :2]
        ax.plot(*c.T, lw=0.8, color="k" if r.articulated else "tab:green")
        centre = np.asarray(r.box.center)[:2]
        near = next((pl for pl in places if np.linalg.norm(pl[0] - centre) < 0.2), None)
        name = r.id[len(r.room) + 1:] if home and r.room else r.id
        if near is None:
            places.append((centre, [name]))
        else:
            near[1].append(name)
    if labels:
        for centre, ids in places:
            ax.text(*centre, "\n".join(ids), fontsize=fontsize, ha="center", va="center",
                    bbox=dict(facecolor="white", alpha=0.7, linewidth=0, pad=1))


def plan_array(layout, receptacles, floorplan=None, height_px: int = 480, labels: bool = False) -> np.ndarray:
    """`draw_plan` rendered to an RGB uint8 image `height_px` high (a contact sheet's or a report's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = layout.bounds()[:2, :2]
    lx, ly = hi - lo
    fig, ax = plt.subplots(figsize=(4.8 * lx / ly, 4.8), dpi=height_px / 4.8)
    draw_plan(ax, layout, receptacles, floorplan, labels=labels, fontsize=4)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.axis("off")
    fig.subplots_adjust(0, 0, 1, 1)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img


def scene_record(env) -> dict:
    """The world, the style, receptacles (id, kind, interior box, joint range, standoff), objects
    (label, instance, pose, receptacle) and clutter (name, instance, receptacle, position)."""
    u = env.unwrapped
    gt = u.ground_truth()
    inst = {n: i.id for n, i in u.instances.items()}
    by_name = {d.name: d for d in u.distractors}
    return {
        "layout_seed": u.layout_seed,
        "world": u.world.to_dict(),
        "style": None if u.style is None else {"index": u.style.index, "name": u.style.name, "split": u.style.split},
        "room": list(u.layout.room),
        **({"scene": "home", **u.layout.plan_json(),
            "room_styles": {k: (None if v is None else {"index": v.index, "name": v.name, "split": v.split})
                            for k, v in u.room_styles.items()}} if hasattr(u.layout, "rooms") else {}),
        "robot_pose": list(u.robot_pose()),
        "receptacles": [r.to_json() for r in u.receptacles],
        "objects": [{"label": n, "instance": inst.get(n), "position": g["position"].tolist(),
                     "quaternion": g["quaternion"].tolist(), "receptacle": g["receptacle"]} for n, g in gt.items()],
        "clutter": [{"name": p.name, "instance": by_name[p.name].instance.id, "receptacle": p.receptacle,
                     "position": np.asarray(p.position).tolist()} for p in u.clutter_placements],
    }


def scene_label(env) -> str:
    """One line naming a kitchen: its layout seed and, in the new world, its style."""
    u = env.unwrapped
    if hasattr(u.layout, "rooms"):
        return (f"home {u.layout_seed}: {len(u.layout.rooms)} rooms"
                + ("" if u.style is None else f", kitchen style {u.style.index} ({u.style.split})"))
    if u.style is None:
        return f"layout {u.layout_seed}"
    return f"layout {u.layout_seed}, style {u.style.index} ({u.style.split})"


def contact_sheet(frames: list[np.ndarray], labels: list[str], width: int = 320, cols: int = 4) -> np.ndarray:
    """The frames (RGB uint8, one size) scaled to `width`, `cols` a row, each with its label below."""
    h, w = frames[0].shape[:2]
    tw, th = width, int(round(width * h / w))
    tiles = []
    for f, text in zip(frames, labels):
        tile = np.full((th + 18, tw, 3), 255, np.uint8)
        tile[:th] = cv2.resize(f[..., :3], (tw, th), interpolation=cv2.INTER_AREA)
        cv2.putText(tile, text, (4, th + 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (20, 20, 20), 1, cv2.LINE_AA)
        tiles.append(tile)
    while len(tiles) % cols:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.concatenate(tiles[k:k + cols], axis=1) for k in range(0, len(tiles), cols)]
    return np.concatenate(rows, axis=0)
