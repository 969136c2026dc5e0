"""A run's directory: config.toml, history.csv, champion.json, summary.json, fitness.png, checkpoints/,
and what the CLI adds there: champions.mcap (`evolve`), joints_g*_s*.png (`plot`).

Every file is written to a temp file in the same directory and renamed into place, so a
reader (or a crash) never sees half a file. An existing run is never replaced unless the
caller asks (`overwrite`), and then only the files a run writes are removed.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from mjx_biped import provenance
from mjx_biped.errors import ConfigError, LogError
from mjx_biped.log.layout import LOG_NAME
from mjx_biped.problem.history import History
from mjx_biped.run import checkpoint

FILE_MODE = 0o644
# glob patterns of the files a run (and the CLI around it) writes in its directory; --overwrite removes them
ARTIFACTS = ("config.toml", "history.csv", "champion.json", "summary.json", "fitness.png", "fitness_generations.png",
             LOG_NAME, "joints_g*_s*.png")  # fmt: skip
# what a run has written when it stops before its first generation (compiling): no results
LEFT_BEFORE_FIRST = ("config.toml", LOG_NAME)


def write_atomic(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, FILE_MODE)  # mkstemp makes files private; a run's files are ordinary ones
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def jsonable(x: Any) -> Any:
    """Strict-JSON values: arrays as lists, non-finite floats as the strings "inf", "-inf", "nan"."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def _cell(v: Any) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))  # round-trips exactly; nan, inf as Python writes them


class RunDir:
    """The files of one run under `path`."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.checkpoints = self.path / "checkpoints"

    def holds_run(self) -> bool:
        """Whether the directory holds results: a checkpoint, a run's file (`ARTIFACTS`) or a log with a
        complete generation. What a run leaves before its first generation (`LEFT_BEFORE_FIRST`: its
        config.toml, a log with no generation) is no result: a rerun or `--resume` starts afresh there."""
        if not self.path.is_dir():
            return False
        if checkpoint.generations(self.checkpoints):
            return True
        if any(p.name not in LEFT_BEFORE_FIRST for p in self.artifacts()):
            return True
        log = self.path / LOG_NAME
        if not log.is_file() or log.stat().st_size == 0:
            return False
        from mjx_biped.log import read_log  # the log package imports this module's helpers

        try:
            return bool(read_log(log).generations)
        except LogError:
            return True  # unreadable but not empty: never delete what we cannot judge

    def artifacts(self) -> list[Path]:
        """The run's files (`ARTIFACTS`) that exist in its directory."""
        return sorted({p for a in ARTIFACTS for p in self.path.glob(a) if p.is_file() or p.is_symlink()})

    def plan(self, resume: bool, overwrite: bool) -> bool:
        """Whether the run continues from a checkpoint (else it starts at generation 0); refuses to
        replace results unless `overwrite`. Changes nothing on disk."""
        if resume and overwrite:
            raise ConfigError("--resume and --overwrite: choose one (continue the run, or replace it)")
        if self.path.exists() and not self.path.is_dir():
            raise ConfigError(f"--out: {self.path} exists and is not a directory")
        if resume:
            if checkpoint.generations(self.checkpoints):
                return True
            if self.holds_run():
                raise ConfigError(f"--resume: no checkpoint in {self.checkpoints}, but {self.path} holds results "
                                  "(pass --overwrite to replace them)")  # fmt: skip
            return False  # stopped before its first generation: nothing to continue
        if self.holds_run() and not overwrite:
            raise ConfigError(
                f"{self.path} already holds a run; pass --overwrite to replace it, --resume to continue it, "
                "or --out DIR to write elsewhere"
            )
        return False

    def prepare(self, resume: bool, overwrite: bool) -> bool:
        """Make the directory ready (`plan`); returns whether the run resumes. A fresh start removes
        the files of the run there, if any: replaced (`overwrite`) or left before a first generation."""
        resumes = self.plan(resume, overwrite)
        if not resumes:
            for path in self.artifacts():
                path.unlink(missing_ok=True)
            for g in checkpoint.generations(self.checkpoints):
                checkpoint.path_for(self.checkpoints, g).unlink()
        self.path.mkdir(parents=True, exist_ok=True)
        return resumes

    def status(self) -> str | None:
        """summary.json's status ("running", "interrupted", "complete"), None without a readable one."""
        try:
            summary = json.loads((self.path / "summary.json").read_text())
        except (OSError, ValueError):
            return None
        return summary.get("status") if isinstance(summary, dict) else None

    def finished(self, config_toml: str, code_sha256: str) -> bool:
        """Whether the directory holds a complete run of exactly this resolved config, code and
        bit-deciding setting (the latest checkpoint, written at the end, holds the code digest and
        `provenance.run_bits`)."""
        if self.config_text() != config_toml or self.status() != "complete":
            return False
        meta = self.latest_meta()
        if meta is None or meta.get("code_sha256") != code_sha256:
            return False
        return not provenance.run_differences(meta.get("bits") or {}, provenance.run_bits())

    def latest_meta(self) -> dict | None:
        """The latest checkpoint's meta; None without a readable one."""
        gens = checkpoint.generations(self.checkpoints)
        try:
            return checkpoint.peek(checkpoint.path_for(self.checkpoints, gens[-1]))[0] if gens else None
        except LogError:
            return None

    def write_config(self, config_toml: str, bits: dict[str, dict[str, str]]) -> None:
        """config.toml: the resolved experiment after a comment block of what decides its bits."""
        self.write_text("config.toml", provenance.config_header(bits) + config_toml)

    def config_text(self) -> str | None:
        """config.toml's experiment (its bits header left out); None where unreadable."""
        try:
            return provenance.strip_config_header((self.path / "config.toml").read_text())
        except OSError:
            return None

    def write_text(self, name: str, text: str) -> None:
        write_atomic(self.path / name, text.encode())

    def write_json(self, name: str, obj: Any) -> None:
        self.write_text(name, json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")

    def write_history(self, history: History) -> None:
        cols = history.columns
        names = list(cols)
        lines = [",".join(names)]
        lines += [",".join(_cell(cols[c][i]) for c in names) for i in range(len(history))]
        self.write_text("history.csv", "\n".join(lines) + "\n")

    def write_plot(self, history: History, title: str) -> str | None:
        """fitness.png (best, mean +- std, the champion alone, best ever per generation); returns a note
        if it could not."""
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
            from matplotlib.ticker import MaxNLocator
        except ImportError:
            return "matplotlib is not installed: fitness.png skipped (pip install 'mjx-biped[plot]')"
        c = history.columns
        g = c["generation"]
        fig = Figure(figsize=(7, 6), dpi=110)
        FigureCanvasAgg(fig)
        pop, top = fig.subplots(2, 1, sharex=True)
        finite = lambda a: np.where(np.isfinite(a), a, np.nan)  # noqa: E731
        mean, std = finite(c["fitness_mean"]), finite(c["fitness_std"])
        pop.fill_between(g, mean - std, mean + std, alpha=0.2, label="mean +- std")
        pop.plot(g, mean, label="mean")
        pop.plot(g, finite(c["fitness_best"]), label="best")
        pop.set(ylabel="fitness", title=title)
        # the best on its own scale: its gains are often small next to the population's spread
        top.plot(g, finite(c["fitness_best"]), "o-", ms=3, color="C1", label="best of the generation (GA)")
        if "fitness_resim" in c:  # the champion alone; red where that does not reproduce the GA's score
            top.plot(g, finite(c["fitness_resim"]), "x", color="C0", label="champion alone")
            bad = c["reproduces"] == 0
            if bad.any():
                top.plot(g[bad], finite(c["fitness_resim"][bad]), "x", ms=8, color="red", label="does not reproduce")
        top.plot(g, finite(c["best_ever"]), "--", color="C2", label="best ever (reproducing, alone)")
        top.set(xlabel="generation", ylabel="best fitness")
        top.xaxis.set_major_locator(MaxNLocator(integer=True))  # whole generations
        for ax in (pop, top):
            ax.grid(alpha=0.3)
            ax.legend(loc="lower right")
        fig.tight_layout()
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".fitness.png.", suffix=".tmp")
        os.close(fd)
        try:
            fig.savefig(tmp, format="png")
            os.chmod(tmp, FILE_MODE)
            os.replace(tmp, self.path / "fitness.png")
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return None
