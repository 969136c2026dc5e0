"""What `--resume` checks before continuing a run from its latest checkpoint.

A checkpoint continues only the run it was written by: the same experiment (its fingerprint:
everything but run.generations and [log]), the same population shape, and the same simulation
and fitness code (`Problem.code_digest`, stored as meta.code_sha256, as the champion log
does), made under the same bit-deciding setting (`provenance.run_bits`). The config checks run
before anything is built or compiled, so a wrong `--set` costs nothing; changed code is refused
unless the user passes `--allow-code-change`, another setting unless `--allow-setting-change`.
"""

from __future__ import annotations

from pathlib import Path

from mjx_biped import provenance
from mjx_biped.errors import ConfigError, LogError
from mjx_biped.problem.history import History
from mjx_biped.problem.protocol import Problem, RunSettings
from mjx_biped.run import checkpoint
from mjx_biped.run.folder import RunDir
from mjx_biped.run.generation import RunState


def latest(run_dir: RunDir) -> Path:
    """The latest checkpoint of a run directory (one must exist)."""
    return checkpoint.path_for(run_dir.checkpoints, checkpoint.generations(run_dir.checkpoints)[-1])


def preflight(
    run_dir: RunDir,
    settings: RunSettings,
    problem: Problem,
    allow_code_change: bool = False,
    allow_setting_change: bool = False,
) -> list[str]:
    """Refuse (ConfigError, one line) a checkpoint the experiment cannot continue; returns notes
    (code or setting changes the user allowed). Reads only the checkpoint: nothing is compiled."""
    path = latest(run_dir)
    meta, shape = checkpoint.peek(path)
    if len(shape) != 2:
        raise LogError(f"{path}: state.ga.pool.genomes has shape {list(shape)}, expected [population, genes]")
    if shape[0] != settings.population:
        raise ConfigError(
            f"run.population: the checkpoint {path} holds {shape[0]} genomes, the experiment {settings.population}; "
            "a resumed run keeps its population (start a new run: --out DIR or --overwrite)"
        )
    if shape[1] != problem.size:
        encoder = problem.champion_info().get("encoder", problem.name)
        raise ConfigError(
            f"genome: the checkpoint {path} holds {shape[1]} genes per genome, the experiment's {encoder} "
            f"encoder {problem.size}; a resumed run keeps its genome (start a new run: --out DIR or --overwrite)"
        )
    if meta.get("fingerprint") != settings.fingerprint:
        raise ConfigError(
            f"--resume: the experiment differs from the one checkpointed in {run_dir.path} "
            "(only run.generations and [log] may change)"
        )
    last = meta.get("generation")
    if isinstance(last, int) and last > settings.generations:
        raise ConfigError(f"--resume: the run is at generation {last}, past run.generations ({settings.generations})")
    notes = _setting_notes(path, meta, allow_setting_change)
    written, now = meta.get("code_sha256"), problem.code_digest()
    if written == now:
        return notes
    what = (
        f"the checkpoint {path} predates code digests: whether the simulation or fitness code changed is unknown"
        if written is None
        else f"the simulation or fitness code changed since the checkpoint {path} (code_sha256 {written}, now {now})"
    )
    if not allow_code_change:
        raise ConfigError(f"--resume: {what}; pass --allow-code-change to continue it anyway, or --overwrite")
    return [*notes, f"--allow-code-change: {what}; continuing with the code of now"]


def _setting_notes(path: Path, meta: dict, allowed: bool) -> list[str]:
    """Refuse a checkpoint made under another bit-deciding setting (`provenance.run_bits`: device,
    XLA:CPU's code generation, versions) unless allowed; the note when allowed."""
    diff = provenance.run_differences(meta.get("bits") or {}, provenance.run_bits())
    if not diff:
        return []
    what = f"the checkpoint {path} was made under another setting ({'; '.join(diff[:4])}" + (
        f"; {len(diff) - 4} more)" if len(diff) > 4 else ")"
    )
    if not allowed:
        raise ConfigError(f"--resume: {what}: the run would mix two programs' bits; pass --allow-setting-change "
                          "to continue it anyway, or --overwrite")  # fmt: skip
    return [f"--allow-setting-change: {what}; continuing under this one (the run mixes both)"]


def load(run_dir: RunDir, settings: RunSettings, template: RunState) -> tuple[RunState, History, float, int]:
    """(state, history, wall seconds so far, generation) of the latest checkpoint, checked against
    `template` (`checkpoint.load`) after `preflight`."""
    path = latest(run_dir)
    state, arrays, meta = checkpoint.load(path, template)
    last = int(meta["generation"])
    if last and "fitness_resim" not in arrays:
        raise ConfigError(
            f"--resume: the checkpoint in {run_dir.path} predates re-simulated champions (no fitness_resim "
            "in its history); start the run again with --overwrite"
        )
    return state, History.from_arrays(arrays), float(meta["wall_s"]), last
