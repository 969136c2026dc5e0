"""One run's host side: its run directory, resume, history, re-simulated champions, sinks, checkpoints.

`run_loop.run_group` advances the GA on the device and hands each member run its chunk's
stats and state (`absorb`); everything a run writes is decided here, the same for a run
alone (`evolve`) and a member of a sweep group.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import jax
import numpy as np

from mjx_biped import provenance
from mjx_biped.ga.engine import Engine
from mjx_biped.ga.state import GAState
from mjx_biped.ga.stats import GenerationStats
from mjx_biped.problem.champion import GenerationSink
from mjx_biped.problem.experiment import Experiment
from mjx_biped.problem.history import History
from mjx_biped.problem.reproduce import check_chunk, tolerance
from mjx_biped.problem.resimulate import Resimulator, controller_json
from mjx_biped.run import checkpoint
from mjx_biped.run import resume as resume_checks
from mjx_biped.run.folder import RunDir
from mjx_biped.run.outputs import champion_doc, controller_arrays, metadata, records, write_outputs
from mjx_biped.run.progress import Progress, number
from mjx_biped.run.resim_workers import ResimPool
from mjx_biped.sim import model


@dataclasses.dataclass(frozen=True)
class RunResult:
    out_dir: Path
    state: GAState
    history: History
    champion: dict  # what champion.json holds
    summary: dict  # what summary.json holds


class MemberRun:
    """A run directory made ready (planned, checked, resumed) before anything compiles."""

    def __init__(
        self,
        exp: Experiment,
        out_dir: str | Path,
        engine: Engine | Callable[[], Engine],
        context: Any,
        sinks: Sequence[GenerationSink] = (),
        resume: bool = False,
        overwrite: bool = False,
        progress: Progress | None = None,
        extra_metadata: dict | None = None,
        allow_code_change: bool = False,
        allow_setting_change: bool = False,
    ) -> None:
        self.exp, self.sinks = exp, list(sinks)
        self.run_dir = run_dir = RunDir(out_dir)
        resume = run_dir.plan(resume, overwrite)
        # before any compile
        notes = resume_checks.preflight(run_dir, exp, allow_code_change, allow_setting_change) if resume else []
        run_dir.prepare(resume, overwrite)
        self.progress = progress or Progress(exp.generations, quiet=True)
        for note in notes:
            self.progress.message(note)
        self.params = exp.ga.params(exp.encoder.size)
        k_init, k_ga = jax.random.split(jax.random.PRNGKey(exp.seed))
        # built only now, after the checks above (a refused resume builds nothing); a callable context too
        engine = engine() if callable(engine) else engine
        self.context = context = context() if callable(context) else context
        self.state = engine.init(k_ga, exp.initial_population(k_init), context)
        self.history, self.wall_before, self.resumed_from = History(), 0.0, None
        if resume:
            self.state, self.history, self.wall_before, self.resumed_from = resume_checks.load(run_dir, exp, self.state)
            done_note = " (already complete)" if self.resumed_from == exp.generations else ""
            self.progress.message(f"resuming {exp.name} at generation {self.resumed_from}{done_note}")
        self.bits = provenance.run_bits()  # what decides this run's bits; a resume refuses other ones
        run_dir.write_config(exp.toml(), self.bits)
        self.extra_metadata = extra_metadata
        evaluated = engine.structure.children
        self.n_steps = evaluated * exp.scenarios.force.shape[0] * exp.objective.episode.n_steps(exp.biped.timestep)
        # every champion alone, on the CPU: what the champion logger writes and replay reproduces
        self.resim = Resimulator(exp.spec(), model.mjcf(exp.biped), exp.log.record_every)
        self.t_start = time.perf_counter()
        self.timing = {"compile_s": 0.0, "run_s": 0.0, "resim_s": 0.0}
        self.done = int(self.state.generation)
        self.code = resume_checks.digest(exp)  # a resume refuses a checkpoint of other code
        self.last_saved = self.done if resume else -1
        self.summary: dict = {}
        self.started: list[GenerationSink] = []

    def begin(self) -> None:
        """The run's wall clock starts now (a sweep's later groups wait for the earlier ones)."""
        self.t_start = time.perf_counter()

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.t_start

    @staticmethod
    def note_all(runs: Sequence[MemberRun], text: str) -> None:
        """A message on every distinct progress display of `runs` (a sweep's members share one)."""
        shown = [getattr(r.progress, "shared", r.progress) for r in runs]
        for p in {id(p): p for p in shown}.values():
            p.message(text)

    def start_sinks(self) -> None:
        exp = self.exp
        for sink in self.sinks:
            meta = metadata(exp, self.resumed_from, self.extra_metadata)
            sink.start(exp.spec(), model.mjcf(exp.biped), exp.toml(), meta)
            self.started.append(sink)

    def warm_up(self, pool: ResimPool | None = None) -> Callable[[], Any]:
        """Compile the champion re-simulation now (the first genome of the population alone; in a
        worker of `pool` if given); returns what waits for it."""
        ctrl = controller_arrays(self.exp, np.asarray(self.state.population[0]))
        if pool is None:
            self.resim(ctrl)
            return lambda: None
        r = self.resim
        return pool.submit(r.spec_json, r.mjcf, r.record_every, [controller_json(ctrl)]).result

    def resimulate(self, stats: GenerationStats, pool: ResimPool | None = None) -> Callable[[], tuple]:
        """A chunk's champions re-simulated alone, here or in a worker of `pool`: returns what waits for
        (controllers, re-simulations, seconds). Thread-safe across member runs."""
        t1 = time.perf_counter()
        controllers = [controller_arrays(self.exp, g) for g in stats.champion]
        if pool is None:
            resims = [self.resim(c) for c in controllers]
            return lambda: (controllers, resims, time.perf_counter() - t1)
        r = self.resim
        future = pool.submit(r.spec_json, r.mjcf, r.record_every, [controller_json(c) for c in controllers])
        return lambda: (controllers, future.result(), time.perf_counter() - t1)

    def absorb(self, n: int, state: GAState, stats: GenerationStats, dt: float, resimulated=None) -> None:
        """The next n generations, run on the device in dt seconds: their stats (host) and the state after
        them; `resimulated` is what `resimulate(stats)` gave (computed here when None). The champions
        that reproduce their GA score enter the hall of fame."""
        exp = self.exp
        controllers, resims, resim_s = resimulated or self.resimulate(stats)()
        self.timing["resim_s"] += resim_s
        rep, hof = check_chunk(stats.best, stats.champion, resims, self.state.hall_of_fame)
        state = state.replace(hall_of_fame=hof)  # the hall of fame is the host's
        self.state, self.done = state, self.done + n
        self.timing["run_s"] += dt
        now = self.wall()
        rows = self.history.extend(stats, n * self.n_steps / dt, now - dt + dt * np.arange(1, n + 1) / n, rep)
        t = self.timing
        per_gen = (t["run_s"] + t["resim_s"]) / max(self.done - (self.resumed_from or 0), 1)
        for i, rec in enumerate(records(stats, rows, controllers, resims)):
            g = int(rows["generation"][i])
            best, mean, ever = (float(rows[c][i]) for c in ("fitness_best", "fitness_mean", "best_ever"))
            self.progress.generation(g, best, mean, ever, n * self.n_steps / dt, per_gen * (exp.generations - g - 1))
            if not rep.reproduces[i]:
                self.progress.message(_not_reproduced(g, best, float(rep.fitness[i])))
            for sink in self.started:
                sink.generation(rec)
        every = exp.log.checkpoint_every
        if self.done == exp.generations or (every and self.done % every == 0):
            self.summary = self.save("complete" if self.done == exp.generations else "running")

    def save(self, status: str) -> dict:
        """A checkpoint (unless one of this generation exists) and the run's files; {} before the first generation."""
        exp = self.exp
        if not len(self.history):  # stopped before the first generation: nothing to keep
            return {}
        if self.last_saved != self.done:
            meta = {"generation": self.done, "fingerprint": exp.fingerprint(), "wall_s": self.wall(),
                    "name": exp.name, "code_sha256": self.code, "bits": self.bits}  # fmt: skip
            state = jax.device_get(self.state)
            path = checkpoint.path_for(self.run_dir.checkpoints, self.done)
            checkpoint.save(path, state, self.history.arrays(), meta)
            checkpoint.prune(self.run_dir.checkpoints, exp.log.keep_checkpoints)
            self.last_saved = self.done
        return write_outputs(exp, self.run_dir, self.history, self.timing, status, self.done, self.wall(),
                             self.resumed_from, self.bits)  # fmt: skip

    def interrupted(self) -> None:
        if self.save("interrupted"):
            self.progress.message(f"interrupted: checkpoint at generation {self.done}")

    def close(self) -> Exception | None:
        """Close the progress display and every started sink; the first sink failure (returned, not raised)."""
        self.progress.close()
        error = None
        for sink in self.started:
            try:
                sink.close()
            except Exception as e:  # close every sink; report the first failure
                error = error or e
        return error

    def finish(self) -> RunResult:
        exp = self.exp
        if not self.summary:  # resumed a run that was already complete
            self.summary = write_outputs(exp, self.run_dir, self.history, self.timing, "complete", self.done,
                                         self.wall(), self.resumed_from, self.bits)  # fmt: skip
        title = f"{exp.name}: {exp.objective.fitness.name}, {exp.encoder.name} genome"
        note = self.run_dir.write_plot(self.history, title)
        if note:
            self.progress.message(note)
        return RunResult(self.run_dir.path, self.state, self.history, champion_doc(exp, self.history), self.summary)


def _not_reproduced(g: int, ga: float, resim: float) -> str:
    return (
        f"  gen {g}: the champion does not reproduce alone: GA {number(ga)}, re-simulated {number(resim)} "
        f"(tolerance {tolerance(ga):.3g}); reported by its re-simulation, kept out of the hall of fame"
    )
