"""PNG plots from a run: fitness per generation (from its champions log, or from history.csv
for a --no-mcap run), a champion's joint angles and torques. Every PNG is tagged as ours
(`made_here`), so that `mjx-biped plot` replaces its own files and no one else's."""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.log.reader import RunLog
from mjx_biped.sim.coords import SEED_NAMES
from mjx_biped.sim.model import QPOS_NAMES
from mjx_biped.tools.pushes import Push

# qpos -> seed angles (coords.seed_angles, in numpy)
_SEED_FROM_QPOS = np.array(
    [[0, 0, 1, 1, 1, 0, 0], [0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 1, 0, 0, 0],
     [0, 0, 1, 0, 0, 1, 1], [0, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 1, 0]], dtype=np.float64,
)  # fmt: skip
MEAN_KEYS = ("fitness_mean", "mean")  # population mean in ChampionRecord.stats, as evolve names it
STD_KEYS = ("fitness_std", "std")
SOFTWARE = "mjx-biped plot"  # the PNG tag (tEXt Software) of the plots this module draws
LEFT_STYLE, RIGHT_STYLE = ("-", "#3366cc", 2.2), ("--", "#cc3333", 1.3)  # as the videos' legs
PUSH_COLOUR = "#e01010"
HISTORY_COLUMNS = {"generation": "generation", "best": "fitness_best", "best_ever": "best_ever",
                   "resim": "fitness_resim", "mean": "fitness_mean", "std": "fitness_std"}  # fmt: skip


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: str | os.PathLike) -> None:
    """Save via a temp file + rename: never a half-written PNG."""
    out = Path(out)
    if not out.parent.is_dir():
        raise ConfigError(f"plot: directory {str(out.parent)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=100, metadata={"Software": SOFTWARE})
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a video or plot is for sharing
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def made_here(path: str | os.PathLike) -> bool:
    """Whether the PNG at `path` is one this module drew (its Software tag); False if unreadable."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.format == "PNG" and im.info.get("Software") == SOFTWARE
    except (OSError, ValueError):
        return False


def _num(v) -> float:
    if isinstance(v, str):
        return {"inf": math.inf, "-inf": -math.inf}.get(v, math.nan)
    return float(v)


def fitness_series(log: RunLog) -> dict[str, np.ndarray]:
    """Per complete generation: champion (best), best ever, re-simulated, and population mean/std."""
    gens = sorted(log.generations)
    fit = [log.generations[g].fitness for g in gens]
    pick = lambda keys: np.array([next((_num(f["stats"][k]) for k in keys if k in f["stats"]), math.nan)  # noqa: E731
                                  for f in fit])  # fmt: skip
    return {
        "generation": np.array(gens),
        "best": np.array([_num(f["fitness"]) for f in fit]),
        "best_ever": np.array([_num(f["best_ever_fitness"]) for f in fit]),
        "resim": np.array([_num(f["resim_fitness"]) for f in fit]),
        "mean": pick(MEAN_KEYS),
        "std": pick(STD_KEYS),
    }


def history_series(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The same series as `fitness_series`, from a run's history.csv (fitness_resim: nan if absent)."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ConfigError(f"plot: {path}: cannot read ({e})") from None
    header = rows[0].keys() if rows else []
    need = [c for k, c in HISTORY_COLUMNS.items() if k != "resim" and c not in header]
    if not rows or need:
        raise ConfigError(f"plot: {path}: " + (f"missing column(s) {need}" if rows else "no generation"))
    out = {}
    for key, col in HISTORY_COLUMNS.items():
        try:
            out[key] = np.array([float(r[col]) if col in r else math.nan for r in rows])
        except (TypeError, ValueError):
            raise ConfigError(f"plot: {path}: column {col!r}: not a number in some row") from None
    out["generation"] = out["generation"].astype(np.int64)
    return out


def fitness(log: RunLog, out: str | os.PathLike) -> None:
    """Best / best-ever / mean (+- std) fitness per generation, from a champions log."""
    s = fitness_series(log)
    if len(s["generation"]) == 0:
        raise ConfigError(f"plot: {log.path} holds no complete generation")
    fitness_plot(s, out, f"{log.run['name']}: fitness per generation")


def whole_generations(ax) -> None:
    """Generation ticks at whole numbers only (a run of 4 generations gets no 0.5)."""
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def fitness_plot(s: dict[str, np.ndarray], out: str | os.PathLike, title: str) -> None:
    """Draw series as `fitness_series` returns them (generation 0-based, as everywhere): the
    population (mean +- std, the best) above, the best alone on its own scale below (its gains are
    often small next to the population's spread)."""
    plt = pyplot()
    fig, (pop, top) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, height_ratios=(1, 1.4))
    g = s["generation"]
    if np.any(np.isfinite(s["mean"])):
        pop.plot(g, s["mean"], "-", color="C1", label="population mean")
        if np.any(np.isfinite(s["std"])):
            pop.fill_between(g, s["mean"] - s["std"], s["mean"] + s["std"], color="C1", alpha=0.2, lw=0,
                             label="mean +- std")  # fmt: skip
    pop.plot(g, s["best"], "-", color="C0", label="champion (GA)")
    pop.set(ylabel="fitness", title=title)
    top.plot(g, s["best"], "o-", ms=3, color="C0", label="champion (GA)")
    if np.any(np.isfinite(s["resim"])):
        top.plot(g, s["resim"], "x", color="C3", ms=5, label="champion re-simulated")
    top.plot(g, s["best_ever"], "--", color="C2", label="best ever")
    top.set(xlabel="generation", ylabel="best fitness (own scale)")
    pop.title.set_fontsize(9)
    for ax in (pop, top):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    whole_generations(top)
    fig.tight_layout()
    _save(fig, out)
    plt.close(fig)


def joints(traj: dict[str, np.ndarray], out: str | os.PathLike, title: str = "", pushes: Sequence[Push] = ()) -> None:
    """Seed joint angles (deg) and torques (N m) against time, one panel per joint type: left solid
    blue under right dashed red (both show where they overlap), each push a red line at its start."""
    t = np.asarray(traj["time"], np.float64)
    q = np.asarray(traj["qpos"], np.float64)
    angles = np.asarray(traj["state"], np.float64)[:, :6] if "state" in traj else q @ _SEED_FROM_QPOS.T
    torque = np.asarray(traj["torque"], np.float64)
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(9, 4.8), sharex=True)
    for j, joint in enumerate(("ankle", "knee", "hip")):
        for k, (style, colour, lw) in ((j, LEFT_STYLE), (j + 3, RIGHT_STYLE)):
            axes[0, j].plot(t, np.degrees(angles[:, k]), style, color=colour, lw=lw, label=SEED_NAMES[k])
            axes[1, j].plot(t, torque[:, k], style, color=colour, lw=lw, label=SEED_NAMES[k])
        axes[0, j].set_title(joint, fontsize=9)
        axes[1, j].set_xlabel("time (s)")
    shown = [p for p in pushes if t[0] <= p.start <= t[-1]]
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        for i, p in enumerate(shown):
            ax.axvline(p.start, color=PUSH_COLOUR, lw=0.9, alpha=0.7,
                       label=f"push {abs(p.impulse):.3g} N s" if i == 0 and len(shown) == 1 else
                       (f"{len(shown)} pushes" if i == 0 else None))  # fmt: skip
    for ax in axes[0]:
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("angle (deg)")
    axes[1, 0].set_ylabel("torque (N m)")
    fig.suptitle(f"{title}\ntorso pitch max {np.degrees(np.abs(q[:, QPOS_NAMES.index('root_pitch')]).max()):.2f} deg",
                 fontsize=8)  # fmt: skip
    fig.tight_layout()
    _save(fig, out)
    plt.close(fig)
