"""Frames of a matplotlib stick figure, the fallback where MuJoCo's renderer cannot run: a side
view following the hip over a floor with world-fixed ticks (every 0.25 m, labelled every metre,
so travel shows), the left leg blue and solid, the right red and dashed (told apart where they
overlap), and the push drawn as a red arrow at the hip while it acts."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.log.poses import link_poses

SITES = ("head", "hip", "knee_l", "ankle_l", "knee_r", "ankle_r")
LEFT, RIGHT, TORSO, PUSH = "#3366cc", "#cc3333", "#cc9944", "#e01010"
TICK = 0.25  # m between floor ticks
HALF_VIEW = 1.0  # m of floor shown either side of the hip
ARROW_LENGTH = 0.5  # m


def frames(model: mujoco.MjModel, qpos: np.ndarray, width: int, height: int,
           pushes: Sequence[tuple[float, str] | None] = ()) -> list[np.ndarray]:  # fmt: skip
    """RGB frames of the qpos frames (F, nq); pushes[f]: (force, label) of a push acting at frame f,
    or None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sites = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i): i for i in range(model.nsite)}
    missing = [s for s in SITES if s not in sites]
    if missing:
        raise ConfigError(f"stick figure: the model lacks site(s) {missing}")
    pos = link_poses(model, qpos).site_pos[:, :, [0, 2]]  # x, z
    x_all = pos[:, sites["hip"], 0]
    lo, hi = np.floor((x_all.min() - HALF_VIEW) / TICK), np.ceil((x_all.max() + HALF_VIEW) / TICK)
    ticks = np.arange(lo, hi + 1) * TICK
    dpi = 100
    fig, ax = plt.subplots(figsize=(width / dpi, height / dpi), dpi=dpi)
    fig.subplots_adjust(0.02, 0.02, 0.98, 0.86)
    ax.set_aspect("equal")
    ax.set_ylim(-0.12, 1.75)
    ax.set_xticks([]), ax.set_yticks([])
    ax.axhline(0.0, color="0.35", lw=2)
    metre = np.isclose(ticks, np.round(ticks))
    ax.vlines(ticks[metre], 0.0, 1.75, color="0.85", lw=0.8, zorder=0)  # faint metre lines: travel shows
    ax.vlines(ticks, np.where(metre, -0.07, -0.04), 0.0, color="0.35", lw=np.where(metre, 1.5, 0.8))
    for t in ticks[metre]:
        ax.text(t, -0.11, f"{t:.0f} m", ha="center", va="bottom", fontsize=6, color="0.3", clip_on=True)
    (right,) = ax.plot([], [], "--o", color=RIGHT, lw=3, ms=3, label="right")
    (torso,) = ax.plot([], [], "-", color=TORSO, lw=6, solid_capstyle="round")
    (left,) = ax.plot([], [], "-o", color=LEFT, lw=3, ms=3, label="left")
    ax.legend(handles=[left, right], loc="upper left", fontsize=6, frameon=False, handlelength=2.5)
    arrow = ax.annotate("", (0, 0), (0, 0), arrowprops={"arrowstyle": "-|>", "color": PUSH, "lw": 2.5})
    out = []
    try:
        for f in range(len(pos)):
            p = {s: pos[f, sites[s]] for s in SITES}
            torso.set_data(*np.array([p["hip"], p["head"]]).T)
            left.set_data(*np.array([p["hip"], p["knee_l"], p["ankle_l"]]).T)
            right.set_data(*np.array([p["hip"], p["knee_r"], p["ankle_r"]]).T)
            ax.set_xlim(p["hip"][0] - HALF_VIEW, p["hip"][0] + HALF_VIEW)
            push = pushes[f] if f < len(pushes) else None
            arrow.set_visible(push is not None)  # its label: in the caption
            if push is not None:
                at = (p["hip"] + p["head"]) / 2
                sign = 1.0 if push[0] >= 0 else -1.0
                head = at - (sign * 0.08, 0.0)
                tail = head - (sign * ARROW_LENGTH, 0.0)
                arrow.xy, arrow.xyann = tuple(head), tuple(tail)  # type: ignore[attr-defined]
            fig.canvas.draw()
            out.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    finally:
        plt.close(fig)
    return out
