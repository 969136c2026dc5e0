"""What a run writes besides its checkpoints: champion.json, summary.json, history.csv, the sinks' records.

All built on the host from the run's `History` (re-simulated champions beside the GA's scores).
"""

from __future__ import annotations

import dataclasses
import datetime

import jax
import mujoco
import numpy as np

import mjx_biped
from mjx_biped.problem.champion import ChampionRecord
from mjx_biped.problem.history import GenerationRecord, History
from mjx_biped.problem.protocol import Problem, RunSettings
from mjx_biped.problem.reproduce import ABS_TOL, REL_TOL
from mjx_biped.problem.resimulate import Resim
from mjx_biped.run.folder import RunDir, jsonable


def champion_doc(settings: RunSettings, problem: Problem, history: History) -> dict:
    """The best-ever champion as champion.json holds it (JSON values; non-finite floats as strings):
    the best champion that reproduces, its re-simulated fitness and terms, the GA's beside them, and
    its decoded form (the biped's controller)."""
    i = history.best_index()
    row = history.row(i)
    doc = {
        "name": settings.name,
        "generation": i,
        "fitness": row["fitness_resim"],
        "ga_fitness": row["fitness_best"],
        "reproduces": bool(row["reproduces"]),
        "terms": {t: row[f"{t}_resim"] for t in history.terms()},
        "ga_terms": {t: row[f"{t}_champion"] for t in history.terms()},
        **problem.champion_info(),
        "genome": [float(x) for x in history.champions[i]],
    }
    decoded = problem.decode(history.champions[i])
    if dataclasses.is_dataclass(decoded):  # a controller: its arrays, and its static stage structure
        quiet = getattr(decoded, "quiet_fields", ())  # fields at a default that records leave out
        doc["controller"] = {**{f.name: getattr(decoded, f.name) for f in dataclasses.fields(decoded)
                                if f.name not in quiet},
                             "switch": decoded.switch, "loop_to": decoded.loop_to}  # fmt: skip
    return jsonable(doc)


def metadata(settings: RunSettings, resumed_from: int | None, extra: dict | None) -> dict[str, str]:
    meta = {
        "mjx_biped": mjx_biped.__version__,
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "device": str(jax.devices()[0]),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "fingerprint": settings.fingerprint,
        "resumed_from": "" if resumed_from is None else str(resumed_from),
    }
    return {**meta, **{k: str(v) for k, v in (extra or {}).items()}}


def records(
    record: GenerationRecord, rows: dict[str, np.ndarray], controllers: list, resims: list[Resim]
) -> list[ChampionRecord]:
    """A ChampionRecord per generation of a chunk (host values), with its re-simulation."""
    out = []
    aux = record.aux
    for i in range(rows["generation"].shape[0]):
        out.append(
            ChampionRecord(
                generation=int(rows["generation"][i]),
                genome=np.asarray(record.ga.champion[i]),
                controller=controllers[i],
                fitness=float(rows["fitness_best"][i]),
                terms={k: float(v[i]) for k, v in record.terms_champion.items()},
                metrics={}
                if aux is None
                else {f.name: np.asarray(getattr(aux, f.name)[i]) for f in dataclasses.fields(aux)},  # fmt: skip
                best_ever_fitness=float(rows["best_ever"][i]),
                stats={k: v[i].item() for k, v in rows.items()},
                resim=resims[i],
            )
        )
    return out


def write_outputs(
    settings: RunSettings,
    problem: Problem,
    run_dir: RunDir,
    history: History,
    timing: dict,
    status: str,
    done: int,
    wall_s: float,
    resumed,
    bits: dict,
) -> dict:
    """history.csv, champion.json, summary.json for the generations so far (`bits`: what decided them,
    `provenance.run_bits`); returns the summary."""
    run_dir.write_history(history)
    champ = champion_doc(settings, problem, history)
    run_dir.write_json("champion.json", champ)
    sps = history.columns["steps_per_s"]
    summary = {
        "name": settings.name,
        "status": status,
        "generations_done": done,
        "generations": settings.generations,
        "population": settings.population,
        **problem.summary_info(),
        "genes": problem.size,
        "seed": settings.seed,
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
        "fingerprint": settings.fingerprint,
        "bits": bits,
    }
    run_dir.write_json("summary.json", summary)
    return summary
