"""`run_evolution`: an experiment's GA run, chunk by chunk, with history, checkpoints, sinks and files.

Generations run `log.interval` at a time as one compiled `lax.scan`; after each chunk the
host re-simulates every generation's champion alone (`log.resim`, on the CPU: the program
logs and `mjx-biped replay` run), checks that it reproduces the GA's score
(`ga.reproduce`) and admits it to the hall of fame only if it does, records the history,
reports progress, hands every champion with its re-simulation to the sinks and, every
`log.checkpoint_every` generations and at the end, writes a checkpoint and the run's
files. The device runs the next chunk while the host re-simulates (the generations never read
the hall of fame). The reported result of a champion (champion.json, summary.json, `best_ever`) is its
re-simulation; the GA's score stands beside it. Sinks get `start` once, `generation` per
generation and `close` always (also on an error or Ctrl-C, after which a checkpoint of the
last finished chunk is written).
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import json
import time
from collections.abc import Sequence
from pathlib import Path

import jax
import mujoco
import numpy as np

import genomes.base as genome_registry
import mjx_biped
from mjx_biped import checkpoint, model
from mjx_biped import resume as resume_checks
from mjx_biped.champion import ChampionRecord, GenerationSink
from mjx_biped.episode import Metrics
from mjx_biped.evaluate import Objective
from mjx_biped.experiment import Experiment
from mjx_biped.ga.engine import Engine, GenerationStats
from mjx_biped.ga.history import History
from mjx_biped.ga.options import GAOptions
from mjx_biped.ga.problem import biped_evaluate
from mjx_biped.ga.reproduce import ABS_TOL, REL_TOL, Reproduction, check_chunk, tolerance
from mjx_biped.ga.state import GAState
from mjx_biped.log.resim import Resim, Resimulator
from mjx_biped.progress import Progress, number
from mjx_biped.runs import RunDir, jsonable


@dataclasses.dataclass(frozen=True)
class RunResult:
    out_dir: Path
    state: GAState
    history: History
    champion: dict  # what champion.json holds
    summary: dict  # what summary.json holds


@functools.lru_cache(maxsize=8)
def _engine(encoder: str, options_json: str, objective: Objective, ga: GAOptions) -> Engine:
    enc = genome_registry.get(encoder, **json.loads(options_json))
    return Engine(ga, enc.lower, enc.upper, enc.sigma(), biped_evaluate(enc, objective), host_hall_of_fame=True)


def engine_for(exp: Experiment) -> Engine:
    """The experiment's engine; equal experiments share one (and its compiled chunks)."""
    return _engine(exp.encoder.name, json.dumps(exp.encoder_options, sort_keys=True), exp.objective, exp.ga)


def controller_arrays(exp: Experiment, genome: np.ndarray):
    """The decoded controller of one genome, numpy leaves."""
    ctrl = exp.encoder.decode(jax.numpy.asarray(genome, jax.numpy.float32))
    return jax.tree_util.tree_map(np.asarray, ctrl)


def champion_doc(exp: Experiment, history: History) -> dict:
    """The best-ever champion as champion.json holds it (JSON values; non-finite floats as strings):
    the best champion that reproduces, its re-simulated fitness and terms, the GA's beside them."""
    i = history.best_index()
    row = history.row(i)
    ctrl = controller_arrays(exp, history.champions[i])
    return jsonable(
        {
            "name": exp.name,
            "generation": i,
            "fitness": row["fitness_resim"],
            "ga_fitness": row["fitness_best"],
            "reproduces": bool(row["reproduces"]),
            "terms": {t: row[f"{t}_resim"] for t in history.terms()},
            "ga_terms": {t: row[f"{t}_champion"] for t in history.terms()},
            "encoder": exp.encoder.name,
            "encoder_options": exp.encoder_options,
            "gene_names": list(exp.encoder.gene_names),
            "genome": [float(x) for x in history.champions[i]],
            "controller": {
                **{f.name: getattr(ctrl, f.name) for f in dataclasses.fields(ctrl)},
                "switch": ctrl.switch,
                "loop_to": ctrl.loop_to,
            },
        }
    )


def _metadata(exp: Experiment, resumed_from: int | None, extra: dict | None) -> dict[str, str]:
    meta = {
        "mjx_biped": mjx_biped.__version__,
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "device": str(jax.devices()[0]),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "fingerprint": exp.fingerprint(),
        "resumed_from": "" if resumed_from is None else str(resumed_from),
    }
    return {**meta, **{k: str(v) for k, v in (extra or {}).items()}}


def _records(
    stats: GenerationStats, rows: dict[str, np.ndarray], controllers: list, resims: list[Resim]
) -> list[ChampionRecord]:
    """A ChampionRecord per generation of a chunk (host values), with its re-simulation."""
    out = []
    for i in range(rows["generation"].shape[0]):
        aux: Metrics = stats.aux
        out.append(
            ChampionRecord(
                generation=int(rows["generation"][i]),
                genome=np.asarray(stats.champion[i]),
                controller=controllers[i],
                fitness=float(rows["fitness_best"][i]),
                terms={k: float(v[i]) for k, v in stats.terms_champion.items()},
                metrics={f.name: np.asarray(getattr(aux, f.name)[i]) for f in dataclasses.fields(aux)},
                best_ever_fitness=float(rows["best_ever"][i]),
                stats={k: v[i].item() for k, v in rows.items()},
                resim=resims[i],
            )
        )
    return out


def reproduce_chunk(
    exp: Experiment, resim: Resimulator, stats: GenerationStats, state: GAState
) -> tuple[list, list[Resim], Reproduction, GAState]:
    """Re-simulate a chunk's champions alone and admit those that reproduce to the state's hall
    of fame: (controllers, re-simulations, checks, state with the new hall of fame)."""
    controllers = [controller_arrays(exp, g) for g in stats.champion]
    resims = [resim(c) for c in controllers]
    rep, hof = check_chunk(stats.best, stats.champion, resims, state.hall_of_fame)
    return controllers, resims, rep, state.replace(hall_of_fame=hof)


def run_evolution(
    exp: Experiment,
    out_dir: str | Path,
    sinks: Sequence[GenerationSink] = (),
    resume: bool = False,
    overwrite: bool = False,
    progress: Progress | None = None,
    metadata: dict | None = None,
    allow_code_change: bool = False,
) -> RunResult:
    """Run (or resume) the experiment's GA, writing its run directory under `out_dir`. `resume` on a
    directory without a checkpoint (a run stopped before its first generation) starts afresh."""
    run_dir = RunDir(out_dir)
    resume = run_dir.plan(resume, overwrite)
    notes = resume_checks.preflight(run_dir, exp, allow_code_change) if resume else []  # before any compile
    run_dir.prepare(resume, overwrite)
    progress = progress or Progress(exp.generations, quiet=True)
    for note in notes:
        progress.message(note)
    engine = engine_for(exp)
    context = (model.load(exp.biped), exp.scenarios)
    k_init, k_ga = jax.random.split(jax.random.PRNGKey(exp.seed))
    state = engine.init(k_ga, exp.initial_population(k_init))
    history, wall_before, resumed_from = History(), 0.0, None
    if resume:
        state, history, wall_before, resumed_from = resume_checks.load(run_dir, exp, state)
        done_note = " (already complete)" if resumed_from == exp.generations else ""
        progress.message(f"resuming {exp.name} at generation {resumed_from}{done_note}")
    run_dir.write_text("config.toml", exp.toml())

    n_steps = exp.population * exp.scenarios.force.shape[0] * exp.objective.episode.n_steps(exp.biped.timestep)
    # every champion alone, on the CPU: what the champion logger writes and replay reproduces
    resim = Resimulator(exp.spec(), model.mjcf(exp.biped), exp.log.record_every)
    t_start = time.perf_counter()
    timing = {"compile_s": 0.0, "run_s": 0.0, "resim_s": 0.0}
    done = int(state.generation)
    code = resume_checks.digest(exp)  # a resume refuses a checkpoint of other code
    last_saved = done if resume else -1

    def wall() -> float:
        return wall_before + time.perf_counter() - t_start

    def save(status: str) -> dict:
        nonlocal last_saved
        if not len(history):  # stopped before the first generation: nothing to keep
            return {}
        if last_saved != done:
            meta = {"generation": done, "fingerprint": exp.fingerprint(), "wall_s": wall(), "name": exp.name,
                    "code_sha256": code}  # fmt: skip
            checkpoint.save(checkpoint.path_for(run_dir.checkpoints, done), state, history.arrays(), meta)
            checkpoint.prune(run_dir.checkpoints, exp.log.keep_checkpoints)
            last_saved = done
        return write_outputs(exp, run_dir, history, timing, status, done, wall(), resumed_from)

    chunk_fns = {}

    def compiled(n: int):
        if n not in chunk_fns:
            e, steps = exp.scenarios.force.shape[0], exp.objective.episode.n_steps(exp.biped.timestep)
            progress.message(
                f"compiling {n} generation(s) per call: {exp.population} genomes x {e} scenario(s) x {steps} steps"
            )
            t0 = time.perf_counter()
            chunk_fns[n] = engine.compile(state, context, n)
            timing["compile_s"] += time.perf_counter() - t0
        return chunk_fns[n]

    started = []
    summary: dict = {}
    try:
        if done < exp.generations:
            compiled(min(exp.log.interval, exp.generations - done))
        for sink in sinks:
            sink.start(exp.spec(), model.mjcf(exp.biped), exp.toml(), _metadata(exp, resumed_from, metadata))
            started.append(sink)
        pending = None  # (chunk size, dispatch time, the chunk's outputs not yet read)
        while done < exp.generations:
            if pending is None:
                n = min(exp.log.interval, exp.generations - done)
                pending = (n, time.perf_counter(), compiled(n)(state, context))
            n, t0, (new_state, stats) = pending
            stats = jax.device_get(stats)
            dt = time.perf_counter() - t0
            # the hall of fame is the host's (Engine host_hall_of_fame): the generations never read
            # it, so the device starts the next chunk now and runs it while the host re-simulates
            # this chunk's champions below
            new_state = new_state.replace(hall_of_fame=state.hall_of_fame)
            n_next = min(exp.log.interval, exp.generations - done - n)
            pending = (n_next, time.perf_counter(), compiled(n_next)(new_state, context)) if n_next > 0 else None
            t1 = time.perf_counter()
            controllers, resims, rep, new_state = reproduce_chunk(exp, resim, stats, new_state)
            timing["resim_s"] += time.perf_counter() - t1
            state, done = new_state, done + n
            timing["run_s"] += dt
            now = wall()
            rows = history.extend(stats, n * n_steps / dt, now - dt + dt * np.arange(1, n + 1) / n, rep)
            per_gen = (timing["run_s"] + timing["resim_s"]) / max(done - (resumed_from or 0), 1)
            for i, rec in enumerate(_records(stats, rows, controllers, resims)):
                g = int(rows["generation"][i])
                best, mean, ever = (float(rows[c][i]) for c in ("fitness_best", "fitness_mean", "best_ever"))
                progress.generation(g, best, mean, ever, n * n_steps / dt, per_gen * (exp.generations - g - 1))
                if not rep.reproduces[i]:
                    progress.message(_not_reproduced(g, best, float(rep.fitness[i])))
                for sink in started:
                    sink.generation(rec)
            if done == exp.generations or (exp.log.checkpoint_every and done % exp.log.checkpoint_every == 0):
                summary = save("complete" if done == exp.generations else "running")
    except KeyboardInterrupt:
        if save("interrupted"):
            progress.message(f"interrupted: checkpoint at generation {done}")
        raise
    finally:
        progress.close()
        errors = []
        for sink in started:
            try:
                sink.close()
            except Exception as e:  # close every sink; report the first failure
                errors.append(e)
        if errors:
            raise errors[0]
    if not summary:  # resumed a run that was already complete
        summary = write_outputs(exp, run_dir, history, timing, "complete", done, wall(), resumed_from)
    note = run_dir.write_plot(history, f"{exp.name}: {exp.objective.fitness.name}, {exp.encoder.name} genome")
    if note:
        progress.message(note)
    return RunResult(run_dir.path, state, history, champion_doc(exp, history), summary)


def _not_reproduced(g: int, ga: float, resim: float) -> str:
    return (
        f"  gen {g}: the champion does not reproduce alone: GA {number(ga)}, re-simulated {number(resim)} "
        f"(tolerance {tolerance(ga):.3g}); reported by its re-simulation, kept out of the hall of fame"
    )


def write_outputs(
    exp: Experiment, run_dir: RunDir, history: History, timing: dict, status: str, done: int, wall_s: float, resumed
) -> dict:
    """history.csv, champion.json, summary.json for the generations so far; returns the summary."""
    run_dir.write_history(history)
    champ = champion_doc(exp, history)
    run_dir.write_json("champion.json", champ)
    sps = history.columns["steps_per_s"]
    summary = {
        "name": exp.name,
        "status": status,
        "generations_done": done,
        "generations": exp.generations,
        "population": exp.population,
        "scenarios": int(exp.scenarios.force.shape[0]),
        "genes": exp.encoder.size,
        "seed": exp.seed,
        "best_fitness": champ["fitness"],
        "best_ga_fitness": champ["ga_fitness"],
        "best_reproduces": champ["reproduces"],
        "best_generation": champ["generation"],
        "best_terms": champ["terms"],
        "reproduction": {
            "rel_tol": REL_TOL,
            "abs_tol": ABS_TOL,
            "device": "cpu",
            "not_reproducing": [int(g) for g in np.flatnonzero(history.columns["reproduces"] == 0)],
        },
        "wall_s": wall_s,
        "compile_s": timing["compile_s"],
        "resim_s": timing.get("resim_s", 0.0),
        "steps_per_s_mean": float(np.mean(sps)) if sps.size else float("nan"),
        "resumed_from": resumed,
        "device": str(jax.devices()[0]),
        "versions": {"mjx_biped": mjx_biped.__version__, "jax": jax.__version__, "mujoco": mujoco.__version__},
        "fingerprint": exp.fingerprint(),
    }
    run_dir.write_json("summary.json", summary)
    return summary
