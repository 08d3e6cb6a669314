"""Builds the kitchen's bodies in a ManiSkill scene from a layout: walls, floor, articulated
cabinets, drawer stacks and the fridge, and the static surfaces.

Geometry is boxes (panels): the physics stays cheap and exact, and every receptacle closes without
gaps, so a closed receptacle hides what is inside. Joint friction and damping are set after
`build()`, because an articulation builder's joint friction is silently dropped (docs/ARCHITECTURE.md).
"""
from __future__ import annotations

import numpy as np
import sapien
from transforms3d.euler import euler2quat

from tasks.layout import (
    COUNTER_THICKNESS,
    DRAWER_FRONT_H,
    HANDLE_OFFSET,
    HANDLE_RADIUS,
    PANEL,
    WALL_HEIGHT,
    KitchenLayout,
    Unit,
)
from tasks.receptacles import (DRAWER_GAP, FRIDGE_DOOR, FRIDGE_WALL, TOE_KICK, Receptacle, cabinet_compartments,
                               fridge_geometry)
from tasks.styles import ROLES, Style, texture_file

# Joint dynamics. PhysX's joint friction is a coefficient on the joint's reaction force (a heavy
# fridge door on its hinge would need a large torque to start), so it stays small; the damping
# (N*s/m, N*m*s/rad) is what makes a released door or drawer stop where it is left.
DRAWER_FRICTION, DRAWER_DAMPING = 0.05, 6.0
DOOR_FRICTION, DOOR_DAMPING = 0.02, 2.0
FRIDGE_DOOR_DAMPING = 8.0
WOOD_DENSITY = 500.0


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> sapien.Pose:
    return sapien.Pose(p=[x, y, z], q=euler2quat(0, 0, yaw))


def _mat(color, roughness: float = 0.6, metallic: float = 0.0) -> sapien.render.RenderMaterial:
    return sapien.render.RenderMaterial(base_color=[*color, 1.0], roughness=roughness, metallic=metallic)


HANDLE_MAT = dict(color=(0.75, 0.75, 0.78), roughness=0.25, metallic=0.9)


class Look:
    """The materials of the furniture's parts. Without a style (the classic world) a part wears the
    colour its layout drew, as it always has; with one, the style's finish for the part's role
    (tasks.styles.ROLES), textured where the finish says so."""

    def __init__(self, style: Style | None = None):
        self.style = style
        self._textures: dict[str, sapien.render.RenderTexture2D] = {}
        self.handle_length = style.handle_length if style is not None else 1.0
        self.shaker = style is not None and style.front_profile == "shaker"

    def material(self, role: str, color, roughness: float = 0.6, metallic: float = 0.0,
                 size: float = 1.0) -> sapien.render.RenderMaterial:
        """The material of a part of `role`; `color`, `roughness`, `metallic`: the classic look's;
        `size`: the part's larger face side in m (how often a style's texture repeats on it)."""
        if self.style is None:
            return _mat(color, roughness, metallic)
        f = self.style.finish(role)
        if f.texture == "none":
            return _mat(f.color, f.roughness, f.metallic)
        repeats = float(max(1, min(8, round(f.scale * size))))
        path = texture_file(f.texture, f.color, seed=self.style.index * 31 + ROLES.index(role), repeats=repeats)
        if path not in self._textures:
            self._textures[path] = sapien.render.RenderTexture2D(path)
        mat = _mat((1.0, 1.0, 1.0), f.roughness, f.metallic)
        mat.base_color_texture = self._textures[path]
        return mat


CLASSIC_LOOK = Look()


def _box(b, center, half, look: Look, role: str, color, phys=None, collide: bool = True,
         density: float = WOOD_DENSITY, roughness: float = 0.6, metallic: float = 0.0) -> None:
    pose = sapien.Pose(p=list(map(float, center)))
    if collide:
        b.add_box_collision(pose=pose, half_size=list(map(float, half)), material=phys, density=density)
    mat = look.material(role, color, roughness, metallic, size=2 * float(max(half)))
    b.add_box_visual(pose=pose, half_size=list(map(float, half)), material=mat)


SHAKER_RAIL = 0.05  # m: the width of a shaker front's frame
SHAKER_DEPTH = 0.006  # m: how far the frame stands proud of the panel


def _front(b, center, half, look: Look, color, phys, role: str = "front", **kw) -> None:
    """A door, drawer or fixed front facing +x; a shaker style adds its frame (rails and stiles, at most
    a third of the front's half sides wide) on the face, as visuals only, so that what the gripper
    touches and pushes stays the slab's."""
    _box(b, center, half, look, role, color, phys, **kw)
    if not look.shaker:
        return
    c, (hx, hy, hz) = np.asarray(center, float), half
    rail = min(SHAKER_RAIL, hy / 3, hz / 3)
    x = c[0] + hx + SHAKER_DEPTH / 2
    for s in (-1, 1):
        _box(b, [x, c[1] + s * (hy - rail / 2), c[2]], [SHAKER_DEPTH / 2, rail / 2, hz], look, role, color,
             collide=False)  # stiles
        _box(b, [x, c[1], c[2] + s * (hz - rail / 2)], [SHAKER_DEPTH / 2, hy - rail, rail / 2], look, role, color,
             collide=False)  # rails


def _bar_handle(b, center: np.ndarray, axis: str, length: float, phys, look: Look) -> None:
    """A bar handle standing off the front (+x) by HANDLE_OFFSET: a bar and two posts. A style
    scales its length (its section and standoff, what the fingers close on, stay)."""
    c = np.asarray(center, dtype=float)
    length *= look.handle_length
    r = HANDLE_RADIUS
    half = [r, length / 2, r] if axis == "horizontal" else [r, r, length / 2]
    _box(b, c, half, look, "handle", HANDLE_MAT["color"], phys, roughness=0.25, metallic=0.9, density=2000)
    for s in (-1, 1):
        off = np.array([0, s * (length / 2 - r), 0]) if axis == "horizontal" else np.array([0, 0, s * (length / 2 - r)])
        post_c = c + off - np.array([HANDLE_OFFSET / 2, 0, 0])
        _box(b, post_c, [HANDLE_OFFSET / 2 - 0.001, r * 0.8, r * 0.8], look, "handle", HANDLE_MAT["color"], phys,
             roughness=0.25, metallic=0.9, density=2000)


def _carcass(b, u: Unit, phys, look: Look, front_closed_below: float | None = None) -> None:
    """Base-unit carcass in the unit frame: bottom, top, sides, back, toe kick; open at the front.
    Its height is the unit's (a kitchen's base units: tasks.layout.BASE_HEIGHT; a home's pieces their own)."""
    d, w, h, p = u.depth, u.width, u.height, PANEL
    col = u.color
    _box(b, [0, 0, TOE_KICK + p / 2], [d / 2, w / 2, p / 2], look, "carcass", col, phys)  # bottom
    _box(b, [0, 0, h - p / 2], [d / 2, w / 2, p / 2], look, "carcass", col, phys)  # top
    for s in (-1, 1):
        _box(b, [0, s * (w / 2 - p / 2), h / 2], [d / 2, p / 2, h / 2], look, "carcass", col, phys)  # sides
    _box(b, [-d / 2 + p / 2, 0, h / 2], [p / 2, w / 2, h / 2], look, "carcass", col, phys)  # back
    _box(b, [d / 2 - 0.05, 0, TOE_KICK / 2], [p / 2, w / 2 - p, TOE_KICK / 2], look, "toe_kick", tuple(c * 0.5 for c in col), phys)
    if front_closed_below is not None:  # fixed front panel under the drawers
        z0, z1 = TOE_KICK, front_closed_below
        _front(b, [d / 2 + p / 2, 0, (z0 + z1) / 2], [p / 2, w / 2, (z1 - z0) / 2], look, col, phys)


def build_cabinet(scene, u: Unit, rec: Receptacle, phys, look: Look = CLASSIC_LOOK):
    """A cabinet with one revolute door (hinged on `u.hinge`), as a fixed-root articulation; a unit of
    several compartments (a wardrobe) has a board between each two."""
    b = scene.create_articulation_builder()
    b.initial_pose = _pose(u.x, u.y, u.yaw)
    body = b.create_link_builder()
    body.set_name(f"{u.id}_body")
    _carcass(b=body, u=u, phys=phys, look=look)
    for lo, _ in cabinet_compartments(u)[1:]:  # the boards under the upper compartments
        _box(body, [0, 0, lo - PANEL / 2], [u.depth / 2 - PANEL, u.width / 2 - PANEL, PANEL / 2], look, "carcass",
             u.color, phys)
    door = b.create_link_builder(body)
    door.set_name(f"{u.id}_door_link")
    door.set_joint_name(rec.joint)
    _door_joint(door, rec, axis_pose_z=0.0)
    d, w, p = u.depth, u.width, PANEL
    z0, z1 = TOE_KICK + 0.005, u.height - 0.003
    _front(door, [d / 2 + p / 2, 0, (z0 + z1) / 2], [p / 2, w / 2 - 0.002, (z1 - z0) / 2], look, u.color, phys)
    _bar_handle(door, rec.handle_local, "vertical", 0.14, phys, look)
    art = b.build(name=u.id, fix_root_link=True)
    _set_dynamics(art, DOOR_FRICTION, DOOR_DAMPING)
    return art


def _door_joint(link, rec: Receptacle, axis_pose_z: float) -> None:
    # A revolute joint turns about its frame's x axis: point x up (+z) for a right hinge and down
    # for a left hinge, so that positive q always swings the free edge out of the front.
    q_axis = euler2quat(0, -np.pi / 2, 0) if rec.hinge == "right" else euler2quat(0, np.pi / 2, 0)
    hinge = [float(rec.hinge_local[0]), float(rec.hinge_local[1]), axis_pose_z]
    frame = sapien.Pose(p=hinge, q=q_axis)
    link.set_joint_properties("revolute", limits=[list(rec.joint_range)], pose_in_parent=frame, pose_in_child=frame)


def build_drawer_stack(scene, u: Unit, recs: list[Receptacle], phys, look: Look = CLASSIC_LOOK):
    """A base unit with `len(recs)` drawers (prismatic, pulling out along the unit's +x)."""
    b = scene.create_articulation_builder()
    b.initial_pose = _pose(u.x, u.y, u.yaw)
    body = b.create_link_builder()
    body.set_name(f"{u.id}_body")
    lowest = u.height - len(recs) * DRAWER_FRONT_H
    _carcass(body, u, phys, look, front_closed_below=lowest)
    d, w, p = u.depth, u.width, PANEL
    # Dividers: each drawer slides in its own closed slot.
    for j in range(1, len(recs) + 1):
        z = u.height - j * DRAWER_FRONT_H
        _box(body, [0, 0, z + p / 2], [d / 2 - p, w / 2 - p, p / 2], look, "carcass", u.color, phys)
    for j, rec in enumerate(recs):
        top = u.height - j * DRAWER_FRONT_H
        bottom = top - DRAWER_FRONT_H
        lb = b.create_link_builder(body)
        lb.set_name(f"{rec.id}_link")
        lb.set_joint_name(rec.joint)
        lb.set_joint_properties("prismatic", limits=[list(rec.joint_range)], pose_in_parent=sapien.Pose(),
                                pose_in_child=sapien.Pose())
        # front panel
        _front(lb, [d / 2 + p / 2, 0, (top + bottom) / 2], [p / 2, w / 2 - DRAWER_GAP, DRAWER_FRONT_H / 2 - DRAWER_GAP],
               look, u.color, phys)
        # tray: bottom, two sides, back, inner front (inside the slot, clear of the carcass)
        c, hx = rec.local_center, rec.local_half
        tray_bottom = c[2] - hx[2] - 0.008
        side_h = 2 * hx[2] + 0.008
        tw = hx[1] + 0.008
        inner = tuple(min(1.0, x * 1.15) for x in u.color)
        _box(lb, [c[0], 0, tray_bottom + 0.004], [hx[0] + 0.008, tw, 0.004], look, "drawer_inner", inner, phys)
        for s in (-1, 1):
            _box(lb, [c[0], s * (hx[1] + 0.004), tray_bottom + side_h / 2], [hx[0] + 0.008, 0.004, side_h / 2], look, "drawer_inner", inner, phys)
        _box(lb, [c[0] - hx[0] - 0.004, 0, tray_bottom + side_h / 2], [0.004, tw, side_h / 2], look, "drawer_inner", inner, phys)
        _box(lb, [c[0] + hx[0] + 0.004, 0, tray_bottom + side_h / 2], [0.004, tw, side_h / 2], look, "drawer_inner", inner, phys)
        _bar_handle(lb, rec.handle_local, "horizontal", 0.16, phys, look)
    art = b.build(name=u.id, fix_root_link=True)
    _set_dynamics(art, DRAWER_FRICTION, DRAWER_DAMPING)
    return art


def build_fridge(scene, u: Unit, recs: list[Receptacle], phys, look: Look = CLASSIC_LOOK):
    """A fridge: insulated box with shelves (fixed) and one revolute door with a vertical handle."""
    b = scene.create_articulation_builder()
    b.initial_pose = _pose(u.x, u.y, u.yaw)
    body = b.create_link_builder()
    body.set_name(f"{u.id}_body")
    d, w, h, t = u.depth, u.width, u.height, FRIDGE_WALL
    col = u.color
    inner_col = (0.97, 0.97, 0.97)
    _box(body, [0, 0, TOE_KICK / 2 + 0.02], [d / 2 - 0.05, w / 2 - 0.02, TOE_KICK / 2 + 0.02], look, "fridge_plinth", (0.2, 0.2, 0.2), phys)
    _box(body, [0, 0, TOE_KICK + t / 2], [d / 2, w / 2, t / 2], look, "fridge_inner", inner_col, phys)  # floor
    _box(body, [0, 0, h - t / 2], [d / 2, w / 2, t / 2], look, "fridge", col, phys)  # top
    for s in (-1, 1):
        _box(body, [0, s * (w / 2 - t / 2), (TOE_KICK + h) / 2], [d / 2, t / 2, (h - TOE_KICK) / 2], look, "fridge", col, phys)
    _box(body, [-d / 2 + t / 2, 0, (TOE_KICK + h) / 2], [t / 2, w / 2, (h - TOE_KICK) / 2], look, "fridge", col, phys)
    g = fridge_geometry(u)
    for z in g["boards"][1:-1]:
        _box(body, [(g["x0"] + g["x1"]) / 2, 0, z + PANEL / 2], [(g["x1"] - g["x0"]) / 2, g["y"], PANEL / 2],
             look, "fridge_shelf", (0.85, 0.92, 0.95), phys, roughness=0.1)
    door = b.create_link_builder(body)
    door.set_name(f"{u.id}_door_link")
    door.set_joint_name(recs[0].joint)
    _door_joint(door, recs[0], axis_pose_z=0.0)
    _front(door, [d / 2 + FRIDGE_DOOR / 2, 0, (TOE_KICK + h) / 2], [FRIDGE_DOOR / 2, w / 2 - 0.002, (h - TOE_KICK) / 2 - 0.002],
           look, col, phys, role="fridge", density=300)
    _bar_handle(door, recs[0].handle_local, "vertical", 0.3, phys, look)
    art = b.build(name=u.id, fix_root_link=True)
    _set_dynamics(art, DOOR_FRICTION, FRIDGE_DOOR_DAMPING)
    return art


def build_units(scene, units, receptacles: list[Receptacle], phys, look: Look = CLASSIC_LOOK) -> dict:
    """The articulated units (cabinets, drawer stacks, fridges) among `units`, by unit id; the others
    (tables, a home's sofas and beds) are floor footprints only, their bodies are surfaces'."""
    by_unit: dict[str, list[Receptacle]] = {}
    for r in receptacles:
        by_unit.setdefault(r.unit_id, []).append(r)
    out = {}
    for u in units:
        if u.kind == "cabinet":
            out[u.id] = build_cabinet(scene, u, by_unit[u.id][0], phys, look)
        elif u.kind == "drawers":
            out[u.id] = build_drawer_stack(scene, u, by_unit[u.id], phys, look)
        elif u.kind == "fridge":
            out[u.id] = build_fridge(scene, u, by_unit[u.id], phys, look)
    return out


def _set_dynamics(art, friction: float, damping: float) -> None:
    for j in art.active_joints:
        j.set_friction(friction)
        j.set_drive_properties(stiffness=0.0, damping=damping)


SOFA_BACK, SOFA_BACK_HEIGHT, SOFA_ARM, SOFA_ARM_HEIGHT = 0.2, 0.82, 0.16, 0.6  # m: behind and beside a sofa's seat
HEADBOARD, HEADBOARD_HEIGHT, MATTRESS = 0.06, 1.0, 0.2  # m: behind a bed's mattress, and the mattress's thickness


def build_surface_bodies(scene, layout: KitchenLayout, phys, look: Look = CLASSIC_LOOK, surfaces=None) -> list:
    """The surfaces as static bodies: countertops, the wall shelf (board and brackets) and the table, and
    in a home the sofa (seat, back, arms) and the bed (frame, mattress, headboard); `surfaces`: these
    (a home builds each room's in its own look) instead of the layout's."""
    out = []
    for s in layout.surfaces if surfaces is None else surfaces:
        b = scene.create_actor_builder()
        b.initial_pose = _pose(s.x, s.y, s.yaw)
        kind = s.body
        if kind == "countertop":
            _box(b, [0, 0, s.top - COUNTER_THICKNESS / 2], [s.depth / 2, s.width / 2, COUNTER_THICKNESS / 2], look, "countertop", s.color, phys,
                 roughness=0.3)
        elif kind == "shelf":
            _box(b, [0, 0, s.top - PANEL / 2], [s.depth / 2, s.width / 2, PANEL / 2], look, "shelf", s.color, phys)
            for k in (-1, 1):
                _box(b, [s.depth / 2 - 0.12, k * (s.width / 2 - 0.05), s.top - PANEL - 0.06], [0.12, 0.01, 0.06],
                     look, "bracket", (0.3, 0.3, 0.3), phys)
        elif kind == "sofa":
            d, w = s.depth, s.width
            _box(b, [0, 0, s.top / 2], [d / 2, w / 2, s.top / 2], look, "upholstery", s.color, phys, roughness=0.9)
            _box(b, [-d / 2 - SOFA_BACK / 2, 0, SOFA_BACK_HEIGHT / 2], [SOFA_BACK / 2, w / 2 + SOFA_ARM, SOFA_BACK_HEIGHT / 2],
                 look, "upholstery", s.color, phys, roughness=0.9)
            for k in (-1, 1):
                _box(b, [0, k * (w / 2 + SOFA_ARM / 2), SOFA_ARM_HEIGHT / 2], [d / 2, SOFA_ARM / 2, SOFA_ARM_HEIGHT / 2],
                     look, "upholstery", s.color, phys, roughness=0.9)
        elif kind == "bed":
            d, w = s.depth, s.width
            frame = tuple(c * 0.6 for c in s.color)
            _box(b, [0, 0, (s.top - MATTRESS) / 2], [d / 2, w / 2, (s.top - MATTRESS) / 2], look, "table", frame, phys)
            _box(b, [0, 0, s.top - MATTRESS / 2], [d / 2 - 0.01, w / 2 - 0.01, MATTRESS / 2], look, "linen", s.color, phys,
                 roughness=0.95)
            _box(b, [-d / 2 - HEADBOARD / 2, 0, HEADBOARD_HEIGHT / 2], [HEADBOARD / 2, w / 2, HEADBOARD_HEIGHT / 2], look,
                 "table", frame, phys)
        else:  # table
            _box(b, [0, 0, s.top - 0.02], [s.depth / 2, s.width / 2, 0.02], look, "table", s.color, phys)
            for kx in (-1, 1):
                for ky in (-1, 1):
                    _box(b, [kx * (s.depth / 2 - 0.05), ky * (s.width / 2 - 0.05), (s.top - 0.04) / 2],
                         [0.025, 0.025, (s.top - 0.04) / 2], look, "table_leg",
                         tuple(c * 0.7 for c in s.color), phys)
        out.append(b.build_static(name=s.id))
    return out


def build_room(scene, layout: KitchenLayout, phys, look: Look = CLASSIC_LOOK) -> list:
    """Floor and four walls, static; the room is centred on the origin."""
    lx, ly = layout.room
    t = 0.1
    b = scene.create_actor_builder()
    b.add_plane_collision(sapien.Pose(p=[0, 0, 0], q=[0.7071068, 0, -0.7071068, 0]), material=phys)
    b.add_box_visual(sapien.Pose(p=[0, 0, -0.01]), half_size=[lx / 2 + t, ly / 2 + t, 0.01],
                     material=look.material("floor", layout.floor_color, 0.8, size=max(lx, ly)))
    b.initial_pose = sapien.Pose()
    floor = b.build_static(name="floor")
    w = scene.create_actor_builder()
    for cx, cy, hx, hy in [(lx / 2 + t / 2, 0, t / 2, ly / 2 + t), (-lx / 2 - t / 2, 0, t / 2, ly / 2 + t),
                           (0, ly / 2 + t / 2, lx / 2, t / 2), (0, -ly / 2 - t / 2, lx / 2, t / 2)]:
        _box(w, [cx, cy, WALL_HEIGHT / 2], [hx, hy, WALL_HEIGHT / 2], look, "wall", layout.wall_color, phys, roughness=0.9)
    # a ceiling to look at, visual only (the lights hang below it)
    w.add_box_visual(sapien.Pose(p=[0, 0, WALL_HEIGHT + 0.01]), half_size=[lx / 2 + t, ly / 2 + t, 0.01],
                     material=look.material("ceiling", layout.wall_color, 0.9))
    w.initial_pose = sapien.Pose()
    walls = w.build_static(name="walls")
    return [floor, walls]


def build_home_rooms(scene, home, phys, looks: dict) -> list:
    """A home's floor and walls, static: one floor plane for the physics, each room's floor and its
    side of each wall (tasks.home.wall_strips) in its own look (`looks`: room name -> Look), the
    doorways' thresholds in the looks of the rooms they join; no ceiling (a home is seen from above).
    The floor's actor comes first."""
    from tasks.home import wall_strips

    b = scene.create_actor_builder()
    b.add_plane_collision(sapien.Pose(p=[0, 0, 0], q=[0.7071068, 0, -0.7071068, 0]), material=phys)
    h = 0.05
    for room in home.rooms:
        r = room.rect
        (cx, cy), (sx, sy) = r.center, r.size
        b.add_box_visual(sapien.Pose(p=[cx, cy, -0.01]), half_size=[sx / 2 + h, sy / 2 + h, 0.01],
                         material=looks[room.name].material("floor", room.floor_color, 0.8, size=max(sx, sy)))
    for d in home.doorways:
        g = d.gap()
        (cx, cy), (sx, sy) = g.center, g.size
        room = home.room_named(d.rooms[0])
        b.add_box_visual(sapien.Pose(p=[cx, cy, -0.009]), half_size=[sx / 2, sy / 2, 0.01],
                         material=looks[room.name].material("floor", room.floor_color, 0.8, size=max(sx, sy)))
    b.initial_pose = sapien.Pose()
    floor = b.build_static(name="floor")
    w = scene.create_actor_builder()
    for name, strip in wall_strips(home):
        (cx, cy), (sx, sy) = strip.center, strip.size
        _box(w, [cx, cy, WALL_HEIGHT / 2], [sx / 2, sy / 2, WALL_HEIGHT / 2], looks[name], "wall",
             home.room_named(name).wall_color, phys, roughness=0.9)
    w.initial_pose = sapien.Pose()
    return [floor, w.build_static(name="walls")]
