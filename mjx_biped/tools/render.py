"""Videos of a trajectory: MuJoCo's offscreen renderer where OpenGL is available
(`render_mujoco`: a tracking camera over a checker floor with metre lines), else a matplotlib
stick figure (`render_stick`: floor ticks, legs told apart); written as GIF (Pillow) or MP4
(ffmpeg). Every frame carries a caption (the title, the time and the torso's distance along x),
and the scenario's pushes are drawn as a red arrow while they act (at least PUSH_SHOWN s, so a
1 ms push shows at any frame rate: `pushes.PUSH_SHOWN`).

MuJoCo picks its OpenGL backend when it is imported, from MUJOCO_GL: run with
MUJOCO_GL=egl (or osmesa, with libOSMesa installed) on a machine without a display. Without
one, or if the renderer fails to start, `video` draws the stick figure and says so in its
return value (`mjx_biped.gl` keeps a MUJOCO_GL that cannot work from breaking the import);
`check_renderer("mujoco")` says so before any simulation. An episode that fell is labelled
"fell at 4.71 s" from its fall on, and the video ends FALL_MARGIN after the fall: the frozen
body after it is no part of the motion.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.tools import render_mujoco, render_stick
from mjx_biped.tools.pushes import Push, episode_pushes, pushes_of
from mjx_biped.tools.render_mujoco import RenderUnavailable

__all__ = ["Push", "RenderUnavailable", "check_output", "check_renderer", "episode_pushes", "pushes_of", "video"]

FORMATS = (".gif", ".mp4")
RENDERERS = ("auto", "mujoco", "stick")
FALL_MARGIN = 0.5  # s of video kept after a fall
FALL_COLOUR = (220, 0, 0)  # the fall label's banner
PUSH_TEXT = (255, 90, 90)  # the caption's push line
GIF_COLOURS = 48  # one palette for the whole GIF (from its first frames): unchanged pixels stay unchanged


def push_marks(pushes: Sequence[Push], time: np.ndarray) -> list[tuple[float, str] | None]:
    """Per frame: (force, "push 20 N s") of the push acting then (the latest to start), or None."""
    out: list[tuple[float, str] | None] = []
    for t in np.asarray(time, np.float64):
        acting = [p for p in pushes if p.shown(float(t))]  # for its length, at least PUSH_SHOWN s
        out.append((acting[-1].force, f"push {abs(acting[-1].impulse):.3g} N s") if acting else None)
    return out


def check_renderer(renderer: str) -> None:
    """Fail now, in one line, if `renderer` cannot draw here (`--renderer mujoco` without a working
    OpenGL backend), before a command spends minutes simulating; auto and stick always can."""
    if renderer not in RENDERERS:
        raise ConfigError(f"--renderer: {renderer!r}; valid: {', '.join(RENDERERS)}")
    if renderer == "mujoco":
        try:
            render_mujoco.probe()
        except RenderUnavailable as e:
            raise ConfigError(f"--renderer mujoco: {e}") from None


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


def caption(frames: list[np.ndarray], time: np.ndarray, x: np.ndarray, title: str,
            marks: Sequence[tuple[float, str] | None] = ()) -> list[np.ndarray]:  # fmt: skip
    """Each frame with `title` and "t = 1.25 s, x = 0.43 m" (the torso's distance) in its top-right
    corner, white on a dark box (the fall banner takes the top-left), and in red below them the
    push acting then (`push_marks`), if any."""
    from PIL import Image, ImageDraw, ImageFont

    try:
        font = ImageFont.load_default(size=11)
    except (TypeError, OSError):  # Pillow without FreeType: the fixed bitmap font
        font = ImageFont.load_default()
    out = []
    for f, (t, xf) in enumerate(zip(np.asarray(time, np.float64), np.asarray(x, np.float64), strict=True)):
        im = Image.fromarray(frames[f])
        draw = ImageDraw.Draw(im)
        xf = xf if abs(xf) >= 0.005 else 0.0  # no "-0.00 m"
        lines = [(line, (255, 255, 255)) for line in (title, f"t = {t:.2f} s, x = {xf:+.2f} m") if line]
        mark = marks[f] if f < len(marks) else None
        if mark is not None:
            lines.append((mark[1], PUSH_TEXT))
        boxes = [draw.textbbox((0, 0), text, font=font) for text, _ in lines]
        w, step = im.size[0], max(b[3] - b[1] for b in boxes) + 3
        x0 = w - max(b[2] - b[0] for b in boxes) - 8
        draw.rectangle([x0 - 3, 0, w, 4 + step * len(lines)], fill=(30, 30, 30))
        for i, ((text, colour), b) in enumerate(zip(lines, boxes, strict=True)):
            draw.text((w - (b[2] - b[0]) - 5 - b[0], 3 + i * step - b[1]), text, fill=colour, font=font)
        out.append(np.asarray(im).copy())
    return out


def _palette(frames: list[np.ndarray]):
    """One GIF_COLOURS palette for every frame, from a sample of them (the last, with any fall
    banner, among them): a pixel that does not change keeps its index, and the GIF compresses."""
    from PIL import Image

    pick = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), 16)).round().astype(int))
    sample = np.concatenate([frames[i] for i in pick], axis=0)
    return Image.fromarray(sample).quantize(colors=GIF_COLOURS, method=Image.Quantize.MEDIANCUT)


def _write(frames: list[np.ndarray], out: Path, fps: int) -> None:
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=out.suffix)
    os.close(fd)
    try:
        if out.suffix.lower() == ".gif":
            from PIL import Image

            palette = _palette(frames)
            images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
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
          fall: float | None = None, pushes: Sequence[Push] = ()) -> str:  # fmt: skip
    """Write a video of the qpos frames (F, nq) at times (F,); returns which renderer drew it.
    With `fall` (s: the episode's fall time, from its metrics) it is labelled from then on and ends
    FALL_MARGIN later; `pushes` (`pushes_of`) are drawn while they act."""
    check_output(out)
    if renderer not in RENDERERS:
        raise ConfigError(f"--renderer: {renderer!r}; valid: {', '.join(RENDERERS)}")
    if not 1 <= fps <= 100:
        raise ConfigError(f"--fps: must be 1..100, got {fps}")
    shown = until_fall(time, fall)
    keep = shown[_subsample(np.asarray(time)[shown], fps)]
    qpos, time = np.asarray(qpos)[keep], np.asarray(time)[keep]
    marks = push_marks(pushes, time)
    used = ""
    frames = None
    if renderer in ("auto", "mujoco"):
        try:
            frames = render_mujoco.frames(model, qpos, width, height, marks)
            used = f"MuJoCo renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')})"
        except RenderUnavailable as e:
            if renderer == "mujoco":
                raise ConfigError(f"--renderer mujoco: {e}") from None
            used = f"matplotlib stick figure: {e}"
    if frames is None:
        frames = render_stick.frames(model, qpos, width, height, marks)
        used = used or "matplotlib stick figure"
    frames = caption(frames, time, qpos[:, 0], title, marks)  # qpos[0]: root_x, the torso's travel
    if fall is not None:
        frames = mark_fall(frames, time, fall)
    _write(frames, Path(out), fps)
    return used
