"""Foxglove messages (JSON, the `foxglove.*` schemas in `schemas/`) of a biped's frames.

Each drawn scenario e has its own frame `s{e}`, a lane `LANE` metres along +y from the
world (the biped is planar in x-z, so lanes side by side never overlap): a
`foxglove.FrameTransforms` gives world -> s{e} and s{e} -> s{e}/<body>, and a
`foxglove.SceneUpdate` draws every geom of the logged MJCF (capsules as cylinders),
feet green while on the ground, the COM with its ground projection, and the ground.
Positions are rounded to 10 um and quaternions to 1e-6, which no viewer can tell apart.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjx_biped.log.poses import Poses, name

LANE = 1.0  # m between scenario lanes
_POS, _ROT = 5, 6  # decimals kept
_CONTACT_RGBA = (0.1, 0.8, 0.2, 1.0)
_COM_RGBA = (1.0, 0.85, 0.1, 1.0)
_GROUND_RGBA = (0.45, 0.5, 0.55, 1.0)
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_KINDS = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


def vec(p) -> dict:
    x, y, z = (float(v) for v in p)
    return {"x": x, "y": y, "z": z}


def color(rgba) -> dict:
    r, g, b, a = (float(v) for v in rgba)
    return {"r": r, "g": g, "b": b, "a": a}


def entity(entity_id: str, frame_id: str, ns: int, **primitives: list) -> dict:
    """A foxglove.SceneEntity with every required field; `primitives`: cubes=[...], ..."""
    unknown = set(primitives) - set(_KINDS)
    if unknown:
        raise ValueError(f"unknown primitive kinds {sorted(unknown)}")
    return {
        "timestamp": stamp(ns),
        "frame_id": frame_id,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": True,
        "metadata": [],
        **{k: primitives.get(k, []) for k in _KINDS},
    }


def scene_update(entities: list[dict]) -> dict:
    return {"deletions": [], "entities": entities}


def ground(ns: int, lanes: int, length: float = 20.0) -> dict:
    """A thin slab whose top is the floor, under every lane."""
    cube = {
        "pose": {"position": vec((0.0, (lanes - 1) * LANE / 2, -0.005)), "orientation": _IDENTITY},
        "size": vec((length, LANE * max(lanes, 1), 0.01)),
        "color": color(_GROUND_RGBA),
    }
    return entity("ground", "world", ns, cubes=[cube])


def _template(model: mujoco.MjModel, g: int) -> tuple[str, dict] | None:
    """The primitive kind and the pose-independent fields of geom g (None: not drawn)."""
    t, size = int(model.geom_type[g]), np.asarray(model.geom_size[g], np.float64)
    geom = mujoco.mjtGeom
    d = 2 * float(size[0])
    if t == geom.mjGEOM_SPHERE:
        return "spheres", {"size": vec((d, d, d))}
    if t == geom.mjGEOM_ELLIPSOID:
        return "spheres", {"size": vec(2 * size)}
    if t in (int(geom.mjGEOM_CAPSULE), int(geom.mjGEOM_CYLINDER)):
        length = 2 * float(size[1]) + (d if t == geom.mjGEOM_CAPSULE else 0.0)
        return "cylinders", {"size": vec((d, d, length)), "bottom_scale": 1.0, "top_scale": 1.0}
    if t == geom.mjGEOM_BOX:
        return "cubes", {"size": vec(2 * size)}
    return None  # planes (the ground is drawn once), meshes, heightfields


class Painter:
    """Scene entities and transforms of one model, its per-geom parts computed once."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.bodies = [name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
        geoms = [name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)]
        feet = {"foot_l": 0, "foot_r": 1}
        self.geoms = []  # (geom id, kind, fixed fields, foot index or None)
        for g in range(model.ngeom):
            tpl = _template(model, g)
            if tpl is not None:
                self.geoms.append((g, tpl[0], {**tpl[1], "color": color(model.geom_rgba[g])}, feet.get(geoms[g])))
        self.contact_color, self.com_color = color(_CONTACT_RGBA), color(_COM_RGBA)

    def lists(self, poses: Poses) -> dict[str, list]:
        """Rounded pose arrays as nested lists (rounding whole arrays at once is the fast way)."""
        return {
            "geom_pos": np.round(poses.geom_pos, _POS).tolist(),
            "geom_quat": np.round(poses.geom_quat, _ROT).tolist(),
            "body_pos": np.round(poses.body_pos, _POS).tolist(),
            "body_quat": np.round(poses.body_quat, _ROT).tolist(),
        }

    def biped(self, lane: dict, f: int, ns: int, scenario: int, contacts, com, label: str) -> dict:
        """Scenario `scenario`'s entity at frame f; lane: `lists(...)`, contacts (2,), com (x, z) rounded."""
        prims: dict[str, list] = {"spheres": [], "cylinders": [], "cubes": []}
        pos, rot = lane["geom_pos"][f], lane["geom_quat"][f]
        for g, kind, fixed, foot in self.geoms:
            p, q = pos[g], rot[g]
            prim = {"pose": {"position": {"x": p[0], "y": p[1], "z": p[2]},
                             "orientation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}, **fixed}  # fmt: skip
            if foot is not None and contacts[foot]:
                prim["color"] = self.contact_color
            prims[kind].append(prim)
        cx, cz = com
        at_com = {"position": {"x": cx, "y": 0.0, "z": cz}, "orientation": _IDENTITY}
        prims["spheres"].append({"pose": at_com, "size": vec((0.06, 0.06, 0.06)), "color": self.com_color})
        line = {
            "type": 2,  # LINE_LIST
            "pose": {"position": vec((0.0, 0.0, 0.0)), "orientation": _IDENTITY},
            "thickness": 0.01,
            "scale_invariant": False,
            "points": [{"x": cx, "y": 0.0, "z": cz}, {"x": cx, "y": 0.0, "z": 0.0}],
            "color": self.com_color,
            "colors": [],
            "indices": [],
        }
        text = {
            "pose": {"position": {"x": cx, "y": 0.0, "z": 1.9}, "orientation": _IDENTITY},
            "billboard": True,
            "font_size": 0.08,
            "scale_invariant": False,
            "color": color((1.0, 1.0, 1.0, 1.0)),
            "text": label,
        }
        return entity(f"s{scenario}/biped", f"s{scenario}", ns, lines=[line], texts=[text], **prims)

    def transforms(self, lanes: dict[int, dict], f: int, ns: int) -> dict:
        """world -> s{e} (the lane) and s{e} -> s{e}/<body> for every body but the world."""
        out = []
        t = stamp(ns)
        for e, lane in lanes.items():
            frame = f"s{e}"
            out.append({"timestamp": t, "parent_frame_id": "world", "child_frame_id": frame,
                        "translation": vec((0.0, e * LANE, 0.0)), "rotation": _IDENTITY})  # fmt: skip
            pos, rot = lane["body_pos"][f], lane["body_quat"][f]
            for b in range(1, len(self.bodies)):
                p, q = pos[b], rot[b]
                out.append({"timestamp": t, "parent_frame_id": frame, "child_frame_id": f"{frame}/{self.bodies[b]}",
                            "translation": {"x": p[0], "y": p[1], "z": p[2]},
                            "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}})  # fmt: skip
        return {"transforms": out}
