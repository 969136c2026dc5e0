"""Frames from MuJoCo's offscreen renderer: a camera tracking the torso from the side over a
high-contrast checker floor (0.5 m squares) with a white line and a label at every metre, all
fixed to the world, so travel shows; the push drawn as a red arrow at the torso while it acts.
No shadows: in software OpenGL (EGL on a CPU machine) they cost 7 times the rest of a frame.

Only the rendering copy of the model changes (the floor texture's colours and repeat): the
simulated model, the logged MJCF and every number a run scores are untouched.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence

import mujoco
import numpy as np

from mjx_biped import gl

FLOOR_LIGHT, FLOOR_DARK = (200, 200, 190), (90, 100, 115)  # the checker's two colours (RGB)
FLOOR_REPEAT = 1.0  # the floor material's texrepeat: 0.5 m squares on the infinite plane
CAMERA = {"distance": 3.2, "azimuth": 90.0, "elevation": -12.0}  # from -y, looking along +y
LOOK_HEIGHT = 0.6  # m: the height the camera looks at, above the torso's x
METRE_HALF_WIDTH = 1.0  # m: each metre line spans y in [-1, 1]
VISIBLE = 4  # metre lines drawn either side of the torso
ARROW_LENGTH = 0.6  # m: the push arrow, ending just behind (or before) the torso
ARROW_WIDTH = 0.07  # m
PUSH_RGBA = (0.95, 0.1, 0.1, 1.0)


class RenderUnavailable(RuntimeError):
    """MuJoCo's renderer cannot run here (no OpenGL backend)."""


def _backend_problem() -> str | None:
    if gl.PROBLEM is not None:  # found before mujoco's import, which then ran with rendering disabled
        return gl.PROBLEM
    backend = os.environ.get("MUJOCO_GL", "").lower()
    if backend not in ("egl", "osmesa", "glfw", "glx") and not os.environ.get("DISPLAY"):
        return "MUJOCO_GL is not set and there is no display (set MUJOCO_GL=egl; osmesa needs libOSMesa)"
    return None


def _start(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    problem = _backend_problem()
    if problem is not None:
        raise RenderUnavailable(problem)
    try:
        return mujoco.Renderer(model, height, width, font_scale=mujoco.mjtFontScale.mjFONTSCALE_100)
    except Exception as e:  # noqa: BLE001 - any failure to get a GL context means: fall back
        why = " ".join(str(e).split())[:200]  # one line: some GL errors span several
        raise RenderUnavailable(f"MuJoCo's renderer did not start ({type(e).__name__}: {why})") from None


def probe() -> None:
    """Start (and close) a renderer on an empty model: raises RenderUnavailable if none can run
    here. Cheap (a GL context), so a command checks it before any simulation."""
    _start(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()


def render_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of `model` whose floor material (the plane's) is a high-contrast checker."""
    m = copy.deepcopy(model)
    for g in range(m.ngeom):
        mat = int(m.geom_matid[g])
        if int(m.geom_type[g]) != mujoco.mjtGeom.mjGEOM_PLANE or mat < 0:
            continue
        m.mat_texrepeat[mat] = (FLOOR_REPEAT, FLOOR_REPEAT)
        m.mat_reflectance[mat] = 0.0
        for tex in np.asarray(m.mat_texid[mat]).reshape(-1):
            if tex < 0 or int(m.tex_nchannel[tex]) < 3:
                continue
            h, w, c = int(m.tex_height[tex]), int(m.tex_width[tex]), int(m.tex_nchannel[tex])
            adr = int(m.tex_adr[tex])
            data = m.tex_data[adr : adr + h * w * c].reshape(h * w, c)
            bright = data[:, :3].astype(np.int32).sum(-1)
            light = bright > bright.mean()
            data[light, :3], data[~light, :3] = FLOOR_LIGHT, FLOOR_DARK
            m.tex_data[adr : adr + h * w * c] = data.reshape(-1)
    return m


def _add(scene: mujoco.MjvScene, kind: int, size, pos, rgba, label: str = "") -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    mujoco.mjv_initGeom(g, kind, np.asarray(size, np.float64), np.asarray(pos, np.float64), np.eye(3).reshape(-1),
                        np.asarray(rgba, np.float32))  # fmt: skip
    g.label = label
    return g


def _metres(scene: mujoco.MjvScene, x: float) -> None:
    """A white line across the floor at every whole metre near x, labelled on the camera's side."""
    for k in range(int(np.floor(x)) - VISIBLE, int(np.ceil(x)) + VISIBLE + 1):
        _add(scene, mujoco.mjtGeom.mjGEOM_BOX, (0.015, METRE_HALF_WIDTH, 0.002), (k, 0.0, 0.002), (1, 1, 1, 1))
        _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (0.001, 0, 0), (k + 0.03, -0.8, 0.01), (1, 1, 1, 0), f"{k} m")


def _arrow(scene: mujoco.MjvScene, at: np.ndarray, force: float) -> None:
    """A red arrow along the push's direction, its head just short of the torso's centre of mass."""
    sign = 1.0 if force >= 0 else -1.0
    head = at - np.array([sign * 0.08, 0.15, 0.0])  # a little towards the camera: in front of the body
    tail = head - np.array([sign * ARROW_LENGTH, 0.0, 0.0])
    g = _add(scene, mujoco.mjtGeom.mjGEOM_ARROW, (0, 0, 0), (0, 0, 0), PUSH_RGBA)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, tail, head)
        g.emission = 0.8  # bright red from any side, whatever the light


def frames(model: mujoco.MjModel, qpos: np.ndarray, width: int, height: int,
           pushes: Sequence[tuple[float, str] | None] = ()) -> list[np.ndarray]:  # fmt: skip
    """RGB frames of the qpos frames (F, nq); pushes[f]: (force, label) of a push acting at frame f,
    or None. Raises RenderUnavailable if no OpenGL context can be had."""
    m = render_model(model)
    renderer = _start(m, height, width)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 7x the time of a frame in software GL
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    torso = torso if torso >= 0 else min(1, m.nbody - 1)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
    d = mujoco.MjData(m)
    out = []
    try:
        for f, q in enumerate(np.asarray(qpos, np.float64)):
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            x = float(d.xipos[torso][0])
            cam.lookat[:] = (x, 0.0, LOOK_HEIGHT)
            renderer.update_scene(d, camera=cam)
            _metres(renderer.scene, x)
            push = pushes[f] if f < len(pushes) else None
            if push is not None:
                _arrow(renderer.scene, np.array(d.xipos[torso]), push[0])  # its label: in the caption
            out.append(renderer.render().copy())
    finally:
        renderer.close()
    return out
