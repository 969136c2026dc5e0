"""Videos of a trajectory: MuJoCo's offscreen renderer where OpenGL is available, else a
matplotlib stick figure; written as GIF (Pillow) or MP4 (ffmpeg).

MuJoCo picks its OpenGL backend when it is imported, from MUJOCO_GL: run with
MUJOCO_GL=egl (or osmesa, with libOSMesa installed) on a machine without a display. Without
one, or if the renderer fails to start, `video` draws the stick figure and says so in its
return value (`mjx_biped.gl` keeps a MUJOCO_GL that cannot work from breaking the import).
An episode that fell is labelled "fell at 4.71 s" from its fall on, and the video ends
FALL_MARGIN after the fall: the frozen body after it is no part of the motion.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from mjx_biped import gl
from mjx_biped.errors import ConfigError
from mjx_biped.log.poses import link_poses

FORMATS = (".gif", ".mp4")
RENDERERS = ("auto", "mujoco", "stick")
FALL_MARGIN = 0.5  # s of video kept after a fall
FALL_COLOUR = (220, 0, 0)  # the fall label's banner


class RenderUnavailable(RuntimeError):
    """MuJoCo's renderer cannot run here (no OpenGL backend)."""


def check_output(path: str | os.PathLike) -> None:
    """Fail early on a video path we cannot write: its suffix, its folder, ffmpeg for .mp4."""
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise ConfigError(f"--render: {str(p)!r}: the video must be .gif or .mp4")
    if not p.parent.is_dir():
        raise ConfigError(f"--render: directory {str(p.parent)!r} does not exist")
    if p.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise ConfigError(f"--render: writing {str(p)!r} needs ffmpeg, which is not installed; write a .gif instead")


def _subsample(time: np.ndarray, fps: int) -> np.ndarray:
    """Frame indices at about `fps` frames per second of simulated time."""
    time = np.asarray(time, np.float64)
    if len(time) < 2:
        return np.arange(len(time))
    dt = float(np.median(np.diff(time)))
    step = max(1, round(1.0 / (fps * dt))) if dt > 0 else 1
    return np.arange(0, len(time), step)


def mujoco_frames(model: mujoco.MjModel, qpos: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    """RGB frames from MuJoCo's renderer through the model's `side` camera (if it has one)."""
    if gl.PROBLEM is not None:  # found before mujoco's import, which then ran with rendering disabled
        raise RenderUnavailable(gl.PROBLEM)
    backend = os.environ.get("MUJOCO_GL", "").lower()
    if backend not in ("egl", "osmesa", "glfw", "glx") and not os.environ.get("DISPLAY"):
        raise RenderUnavailable(
            "MUJOCO_GL is not set and there is no display (set MUJOCO_GL=egl; osmesa needs libOSMesa)"
        )
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as e:  # noqa: BLE001 - any failure to get a GL context means: fall back
        why = " ".join(str(e).split())[:200]  # one line: some GL errors span several
        raise RenderUnavailable(f"MuJoCo's renderer did not start ({type(e).__name__}: {why})") from None
    camera = "side" if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "side") >= 0 else -1
    d = mujoco.MjData(model)
    out = []
    try:
        for q in np.asarray(qpos, np.float64):
            d.qpos[:] = q
            mujoco.mj_forward(model, d)
            renderer.update_scene(d, camera=camera)
            out.append(renderer.render().copy())
    finally:
        renderer.close()
    return out


def stick_frames(model: mujoco.MjModel, qpos: np.ndarray, time: np.ndarray, width: int, height: int,
                 title: str = "") -> list[np.ndarray]:  # fmt: skip
    """RGB frames of a side-view stick figure (head, hip, knees, ankles) following the hip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sites = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i): i for i in range(model.nsite)}
    need = ("head", "hip", "knee_l", "ankle_l", "knee_r", "ankle_r")
    missing = [s for s in need if s not in sites]
    if missing:
        raise ConfigError(f"stick figure: the model lacks site(s) {missing}")
    pos = link_poses(model, qpos).site_pos[:, :, [0, 2]]  # x, z
    dpi = 100
    fig, ax = plt.subplots(figsize=(width / dpi, height / dpi), dpi=dpi)
    fig.subplots_adjust(0.02, 0.02, 0.98, 0.9)
    ax.set_aspect("equal")
    ax.set_ylim(-0.05, 1.75)
    ax.set_xticks([]), ax.set_yticks([])
    ax.axhline(0.0, color="0.4", lw=2)
    (torso,) = ax.plot([], [], "-", color="#cc9944", lw=6, solid_capstyle="round")
    (left,) = ax.plot([], [], "-o", color="#4477cc", lw=3, ms=3)
    (right,) = ax.plot([], [], "-o", color="#cc4444", lw=3, ms=3)
    label = ax.set_title(title, fontsize=7)
    out = []
    try:
        for f in range(len(pos)):
            p = {s: pos[f, sites[s]] for s in need}
            torso.set_data(*np.array([p["hip"], p["head"]]).T)
            left.set_data(*np.array([p["hip"], p["knee_l"], p["ankle_l"]]).T)
            right.set_data(*np.array([p["hip"], p["knee_r"], p["ankle_r"]]).T)
            ax.set_xlim(p["hip"][0] - 1.0, p["hip"][0] + 1.0)
            label.set_text(f"{title}  t = {float(time[f]):.2f} s".strip())
            fig.canvas.draw()
            out.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    finally:
        plt.close(fig)
    return out


def until_fall(time: np.ndarray, fall: float | None, margin: float = FALL_MARGIN) -> np.ndarray:
    """Indices of the frames to show: all, or those up to `margin` s after the fall."""
    time = np.asarray(time, np.float64)
    if fall is None:
        return np.arange(len(time))
    return np.flatnonzero(time <= fall + margin + 1e-9)


def mark_fall(frames: list[np.ndarray], time: np.ndarray, fall: float) -> list[np.ndarray]:
    """The frames from the fall on carry a red "fell at 4.71 s" banner in their top-left corner."""
    from PIL import Image, ImageDraw

    out = []
    for f, t in zip(frames, np.asarray(time, np.float64), strict=True):
        if t + 1e-9 < fall:
            out.append(f)
            continue
        im = Image.fromarray(f)
        draw = ImageDraw.Draw(im)
        w, h = im.size
        draw.rectangle([0, 0, max(w // 3, 90), max(h // 12, 16)], fill=FALL_COLOUR)
        draw.text((4, 2), f"fell at {fall:.2f} s", fill=(255, 255, 255))
        out.append(np.asarray(im).copy())
    return out


def _write(frames: list[np.ndarray], out: Path, fps: int) -> None:
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=out.suffix)
    os.close(fd)
    try:
        if out.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT) for f in frames]
            images[0].save(tmp, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0,
                           optimize=True)  # fmt: skip
        else:
            h, w = frames[0].shape[:2]
            cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
                   "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2",
                   "-vcodec", "libx264", tmp]  # fmt: skip
            done = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames), capture_output=True)
            if done.returncode != 0:
                raise ConfigError(f"--render: ffmpeg failed: {done.stderr.decode(errors='replace')[-300:]}")
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a video or plot is for sharing
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def video(model: mujoco.MjModel, qpos: np.ndarray, time: np.ndarray, out: str | os.PathLike, fps: int = 20,
          width: int = 320, height: int = 240, title: str = "", renderer: str = "auto",
          fall: float | None = None) -> str:  # fmt: skip
    """Write a video of the qpos frames (F, nq) at times (F,); returns which renderer drew it.
    With `fall` (s: the episode's fall time, from its metrics) it is labelled from then on and ends
    FALL_MARGIN later."""
    check_output(out)
    if renderer not in RENDERERS:
        raise ConfigError(f"--renderer: {renderer!r}; valid: {', '.join(RENDERERS)}")
    if not 1 <= fps <= 100:
        raise ConfigError(f"--fps: must be 1..100, got {fps}")
    shown = until_fall(time, fall)
    keep = shown[_subsample(np.asarray(time)[shown], fps)]
    qpos, time = np.asarray(qpos)[keep], np.asarray(time)[keep]
    used = ""
    frames = None
    if renderer in ("auto", "mujoco"):
        try:
            frames = mujoco_frames(model, qpos, width, height)
            used = f"MuJoCo renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')})"
        except RenderUnavailable as e:
            if renderer == "mujoco":
                raise ConfigError(f"--renderer mujoco: {e}") from None
            used = f"matplotlib stick figure: {e}"
    if frames is None:
        frames = stick_frames(model, qpos, time, width, height, title)
        used = used or "matplotlib stick figure"
    if fall is not None:
        frames = mark_fall(frames, time, fall)
    _write(frames, Path(out), fps)
    return used
