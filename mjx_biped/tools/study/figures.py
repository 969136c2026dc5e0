"""The seed study's figures, from its files alone: every GA row's best-ever fitness per generation for
each seed (`fitness_curves.png`), and each champion's survival of the evaluation's pushes
(`push_survival.png`: standing rows over the impulse, walkers over the push phase)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mjx_biped.tools.plot import history_series, pyplot, whole_generations
from mjx_biped.tools.study.rows import PUSH_START, ROWS
from mjx_biped.tools.study.table import members, outcomes


def best_ever(history: Path) -> tuple[np.ndarray, np.ndarray, bool]:
    """A history.csv's generations and best-ever fitness; where no champion has reproduced yet (best_ever
    not finite), the best re-simulated so far instead, and False."""
    h = history_series(history)
    resim = np.maximum.accumulate(np.nan_to_num(h["resim"], nan=-np.inf))
    ok = np.isfinite(h["best_ever"])
    return h["generation"], np.where(ok, h["best_ever"], resim), bool(ok.all())


def fitness_curves(root: Path, out: Path) -> Path | None:
    plt = pyplot()
    ga = [(r, ms) for r in ROWS if r.ga and (ms := members(root, r))]
    if not ga:
        return None
    cols = 3
    fig, axes = plt.subplots(math.ceil(len(ga) / cols), cols, figsize=(4.2 * cols, 3.0 * math.ceil(len(ga) / cols)),
                             squeeze=False)  # fmt: skip
    for ax, (row, ms) in zip(axes.flat, ga, strict=False):
        for m in ms:
            g, f, reproduced = best_ever(m.path / "history.csv")
            label = f"seed {m.seed}" + ("" if reproduced else " (dashed: none reproduced yet)")
            ax.plot(g, f, lw=1.2, ls="-" if reproduced else "--", label=label)
        ax.set_title(row.title, fontsize=9)
        ax.set_xlabel("generation", fontsize=8)
        ax.set_ylabel("best ever fitness", fontsize=8)
        ax.tick_params(labelsize=7)
        whole_generations(ax)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(ga) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def push_survival(root: Path, out: Path) -> Path | None:
    plt = pyplot()
    res = outcomes(root)
    stand = [r for r in ROWS if r.kind == "stand" and res[r.key]["eval"]]
    walk = [r for r in ROWS if r.kind == "walk" and res[r.key]["eval"]]
    if not stand and not walk:
        return None
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    for i, row in enumerate(stand):
        c = res[row.key]["eval"]["curve"]
        j, alive, fall = (np.asarray(c[k], float) for k in ("impulse", "alive", "fall_time"))
        duration = res[row.key]["eval"]["duration"]
        order = np.argsort(j[1:]) + 1  # scenario 0 has no push
        stood = np.where(alive[order] > 0, duration, fall[order]) - PUSH_START
        a.plot(j[order], stood + 0.03 * i, marker=".", ms=3, lw=1, label=row.title)
    a.set(xlabel="1 ms push (N s; + forward)", ylabel="time standing after the push (s)",
          title="standing: survival of 1 ms pushes")  # fmt: skip
    a.legend(fontsize=7)
    for i, row in enumerate(walk):
        ev = res[row.key]["eval"]
        j, start, alive = (np.asarray(ev["curve"][k], float)[1:] for k in ("impulse", "start", "alive"))
        colour = np.where(alive > 0, "tab:green", "tab:red" if ev["walking_at_pushes"] else "lightgrey")
        for sign, marker in ((1.0, "^"), (-1.0, "v")):
            k = np.sign(j) == sign
            b.scatter(start[k], np.full(k.sum(), i) + 0.15 * sign, c=colour[k], marker=marker, s=18)
    b.set_yticks(range(len(walk)), [r.title for r in walk], fontsize=7)
    b.set(xlabel="push time (s), 10 N s forward (^) and back (v)",
          title="walkers: green survived, red fell, grey not scored")  # fmt: skip
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def write(root: str | Path) -> list[Path]:
    root = Path(root)
    made = [fitness_curves(root, root / "fitness_curves.png"), push_survival(root, root / "push_survival.png")]
    return [p for p in made if p is not None]
