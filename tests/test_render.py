"""Videos: MuJoCo's renderer when OpenGL is there (EGL), the stick-figure fallback, mp4 needs ffmpeg."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from test_log import shared_log

from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError
from mjx_biped.sim import disturbance, model
from mjx_biped.tools import pushes, render, render_stick


def _swaying(n: int = 41) -> tuple[np.ndarray, np.ndarray]:
    """qpos frames (every 10 ms) of a biped swaying at the ankles and bending a knee."""
    t = np.arange(n) * 0.01
    q = np.zeros((n, len(model.QPOS_NAMES)))
    q[:, 2] = 0.2 * np.sin(2 * np.pi * t / 0.4)  # pitch
    q[:, 3] = -q[:, 2]  # hip_l: keep the left thigh vertical
    q[:, 6] = 0.5 * t / t[-1]  # knee_r bends
    return q, t


def _frames(path) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for i in range(im.n_frames):
        im.seek(i)
        out.append(np.asarray(im.convert("RGB")))
    return out


def test_stick_figure_gif(tmp_path):
    q, t = _swaying()
    out = tmp_path / "stick.gif"
    used = render.video(model.native_model(), q, t, out, fps=20, renderer="stick", title="sway")
    assert used == "matplotlib stick figure"
    frames = _frames(out)
    assert len(frames) == 9 and frames[0].shape == (240, 320, 3)  # 0.4 s at 20 fps: every 5th of 41 frames
    assert np.abs(frames[0].astype(int) - frames[5].astype(int)).sum() > 0  # it moves
    assert out.stat().st_size < 2_000_000


def test_auto_falls_back_without_opengl(tmp_path, monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    q, t = _swaying(11)
    used = render.video(model.native_model(), q, t, tmp_path / "a.gif", renderer="auto")
    assert used.startswith("matplotlib stick figure: MUJOCO_GL is not set")
    with pytest.raises(ConfigError, match="MUJOCO_GL"):
        render.video(model.native_model(), q, t, tmp_path / "b.gif", renderer="mujoco")
    assert not (tmp_path / "b.gif").exists()


_EGL = """
import numpy as np
from mjx_biped.sim import model
from mjx_biped.tools import render
q = np.zeros((11, 7)); q[:, 2] = np.linspace(0, 0.3, 11)
try:
    print(render.video(model.native_model(), q, np.arange(11) * 0.01, {out!r}, renderer="mujoco"))
except Exception as e:
    print("UNAVAILABLE", e)
"""


def test_mujoco_renderer_with_egl(tmp_path):
    out = tmp_path / "egl.gif"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    done = subprocess.run([sys.executable, "-c", _EGL.format(out=str(out))], env=env, capture_output=True, text=True)
    lines = done.stdout.strip().splitlines()
    if not lines or lines[-1].startswith("UNAVAILABLE"):
        pytest.skip(f"no EGL here: {lines[-1] if lines else done.stderr[-300:]}")
    assert lines[-1] == "MuJoCo renderer (MUJOCO_GL=egl)"
    frames = _frames(out)
    assert len(frames) == 3 and frames[0].std() > 10  # frames 0, 5, 10; a picture, not a blank
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0  # the torso pitched


def test_mp4_needs_ffmpeg(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render.shutil, "which", lambda name: None)
    q, t = _swaying(11)
    with pytest.raises(ConfigError, match="needs ffmpeg.*write a .gif instead"):
        render.video(model.native_model(), q, t, tmp_path / "a.mp4")
    with pytest.raises(ConfigError, match=".gif or .mp4"):
        render.check_output(tmp_path / "a.avi")
    assert main(["replay", str(shared_log()), "--render", str(tmp_path / "b.mp4")]) == 2
    assert "needs ffmpeg" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_mp4_with_ffmpeg(tmp_path):
    q, t = _swaying()
    render.video(model.native_model(), q, t, tmp_path / "a.mp4", renderer="stick")
    assert (tmp_path / "a.mp4").stat().st_size > 1000


def test_replay_cli_renders(tmp_path, capsys):
    out = tmp_path / "replay.gif"
    args = ["replay", str(shared_log()), "--render", str(out), "--renderer", "stick", "--fps", "10", "--scenario", "1"]
    assert main(args) == 0
    assert f"wrote {out} (matplotlib stick figure)" in capsys.readouterr().out
    assert len(_frames(out)) == 4  # 0.3 s at 10 fps, and the first frame (tests/test_log.py's episodes)


def test_a_fall_is_labelled_and_ends_the_video_soon_after(tmp_path):
    q, t = _swaying(201)  # 2 s every 10 ms
    fall = 0.5
    full, cut = tmp_path / "full.gif", tmp_path / "cut.gif"
    render.video(model.native_model(), q, t, full, fps=20, renderer="stick")
    render.video(model.native_model(), q, t, cut, fps=20, renderer="stick", fall=fall)
    frames = _frames(cut)
    assert len(_frames(full)) == 41  # 2 s at 20 fps, and the first frame
    assert len(frames) == 21 == round((fall + render.FALL_MARGIN) * 20) + 1  # up to 1.0 s: fall + margin
    red = [int(np.all(np.abs(f[:8, :60].astype(int) - render.FALL_COLOUR) < 40, axis=-1).sum()) for f in frames]
    assert red[:10] == [0] * 10  # before the fall (0.0..0.45 s): no banner
    assert min(red[10:]) > 300  # from 0.5 s on: the red "fell at 0.50 s" banner


_NO_GL = """
import numpy as np
from mjx_biped.sim import model
from mjx_biped.tools import render
q = np.zeros((3, 7)); t = np.arange(3) * 0.01
print(render.video(model.native_model(), q, t, {auto!r}, renderer="auto"))
render.video(model.native_model(), q, t, {forced!r}, renderer="mujoco")
"""


def test_no_working_gl_backend_falls_back_or_is_one_line(tmp_path):
    """MUJOCO_GL naming a backend that cannot work: auto draws the stick figure, mujoco is a ConfigError."""
    auto, forced = tmp_path / "a.gif", tmp_path / "b.gif"
    env = {**os.environ, "MUJOCO_GL": "no-such-gl"}
    code = _NO_GL.format(auto=str(auto), forced=str(forced))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "matplotlib stick figure: MUJOCO_GL='no-such-gl' is not a backend MuJoCo knows " \
                                  "(egl, osmesa, glfw, glx)"  # fmt: skip
    assert "ConfigError: --renderer mujoco: MUJOCO_GL='no-such-gl'" in done.stderr.splitlines()[-1]
    assert auto.exists() and not forced.exists()


def _near(frame: np.ndarray, rgb, tol: int = 40) -> int:
    """How many pixels of `frame` are within `tol` of colour `rgb` in every channel."""
    return int(np.all(np.abs(frame.astype(int) - np.asarray(rgb)) < tol, axis=-1).sum())


def _hex(c: str) -> tuple[int, int, int]:
    return tuple(int(c[i : i + 2], 16) for i in (1, 3, 5))


def test_push_marks_show_a_push_for_at_least_push_shown():
    push = render.Push(1.0, 0.001, 20000.0)
    marks = render.push_marks([push], np.array([0.9, 1.0, 1.2, 1.0 + pushes.PUSH_SHOWN + 0.01, 1.5]))
    assert marks == [None, (20000.0, "push 20 N s"), (20000.0, "push 20 N s"), None, None]
    scen = disturbance.push(np.array([[20000.0, 0.0], [-5000.0, 0.0]]), np.array([[1.0, 2.0], [0.5, 2.0]]),
                            np.array([[0.001, 0.001], [0.002, 0.001]]))  # fmt: skip
    (only,) = render.pushes_of(scen, 1)  # the empty push left out
    assert (only.start, only.force) == (0.5, -5000.0) and only.impulse == pytest.approx(-10.0)


def test_stick_figure_shows_travel_the_push_both_legs_and_a_caption(tmp_path):
    t = np.arange(13) * 0.05
    q = np.zeros((13, len(model.QPOS_NAMES)))
    q[:, 0] = np.linspace(0.0, 0.6, 13)  # the torso travels 0.6 m, its pose unchanged
    q[:, 4] = 0.4  # knee_l bent: the legs apart
    out, still = tmp_path / "walk.gif", tmp_path / "still.gif"
    push = [render.Push(0.2, 0.001, 20000.0)]
    render.video(model.native_model(), q, t, out, fps=20, renderer="stick", title="generation 3, scenario 1",
                 pushes=push)  # fmt: skip
    q_still = q.copy()
    q_still[:, 0] = 0.0
    render.video(model.native_model(), q_still, t, still, fps=20, renderer="stick", pushes=push)
    frames, still_frames = _frames(out), _frames(still)
    floor = slice(200, 235)  # the floor's ticks and labels (the body stands above)
    assert np.abs(frames[0][floor].astype(int) - frames[-1][floor].astype(int)).sum() > 0  # the ticks moved
    assert np.array_equal(still_frames[0][floor], still_frames[-1][floor])  # they are fixed to the world
    red = [_near(f[30:190, :180], _hex(render_stick.PUSH), 20) for f in frames]  # not the right leg's red
    assert red[:4] == [0] * 4 and min(red[4:11]) > 40 and red[11:] == [0, 0]  # 0.2..0.5 s (PUSH_SHOWN)
    assert _near(frames[0], _hex(render_stick.LEFT)) > 50 and _near(frames[0], _hex(render_stick.RIGHT)) > 50
    assert _near(frames[0][:30, 160:], (30, 30, 30), 8) > 500  # the caption's box, top right


_NO_GL_REPLAY = [sys.executable, "-m", "mjx_biped.cli.main", "replay", "LOG", "--render", "OUT", "--renderer", "mujoco"]


def test_replay_renderer_mujoco_without_opengl_fails_before_replaying(tmp_path):
    """`replay --renderer mujoco` with a MUJOCO_GL that cannot work: one line, exit 2, and no replay
    (its summary would come first, after minutes of compiling and simulating)."""
    log = Path(__file__).parent.parent / "results" / "videos" / "manual_pd.mcap"
    cmd = [str(log) if a == "LOG" else str(tmp_path / "v.gif") if a == "OUT" else a for a in _NO_GL_REPLAY]
    env = {**os.environ, "MUJOCO_GL": "no-such-gl"}
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stdout == ""  # nothing replayed
    assert done.stderr.strip().splitlines() == ["error: --renderer mujoco: MUJOCO_GL='no-such-gl' is not a backend "
                                                "MuJoCo knows (egl, osmesa, glfw, glx)"]  # fmt: skip
    assert not (tmp_path / "v.gif").exists()


_EGL_WALK = """
import numpy as np
from mjx_biped.sim import model
from mjx_biped.tools import render
q = np.zeros((13, 7)); q[:, 0] = np.linspace(0, 0.6, 13); t = np.arange(13) * 0.05
try:
    print(render.video(model.native_model(), q, t, {out!r}, fps=20, renderer="mujoco", title="generation 3, scenario 1",
                       pushes=[render.Push(0.2, 0.001, 20000.0)]))
except Exception as e:
    print("UNAVAILABLE", e)
"""


def test_mujoco_video_tracks_over_a_marked_floor_and_draws_the_push(tmp_path):
    out = tmp_path / "walk.gif"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    code = _EGL_WALK.format(out=str(out))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    lines = done.stdout.strip().splitlines()
    if not lines or lines[-1].startswith("UNAVAILABLE"):
        pytest.skip(f"no EGL here: {lines[-1] if lines else done.stderr[-300:]}")
    frames = _frames(out)
    assert len(frames) == 13
    floor = slice(150, 240)
    assert np.abs(frames[0][floor].astype(int) - frames[-1][floor].astype(int)).mean() > 5  # the floor moved by
    torso = [_near(f[20:110, 140:180], (200, 150, 75), 50) for f in frames]  # in the middle: the camera follows
    assert min(torso) > 100
    red = [_near(f[30:150, :150], (185, 50, 50), 25) for f in frames]  # the arrow, behind (left of) the torso
    assert red[:4] == [0] * 4 and min(red[4:11]) > 30 and red[11:] == [0, 0]
    assert _near(frames[0][:30, 160:], (30, 30, 30), 8) > 500  # the caption's box, top right
