"""Experiment files: a TOML schema, its validation, and its resolution into the run's objects.

Tables: [run] [model] [episode] [disturbance] [starts] [genome] [fitness] [ga] [log]. Everything is
checked before anything runs: an unknown table or key (the valid ones are listed), a wrong
type or an out-of-range value raises `ConfigError` naming the dotted key. `--set a.b=v`
overrides (v parsed as a TOML value, else taken as a string) apply before validation.
The resolved config (every default filled) is what a run writes as its config.toml.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import inspect
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import jax
import jax.numpy as jnp
import numpy as np

import fitness.base as fitness_registry
import genomes.base as genome_registry
from mjx_biped.errors import BipedError, ConfigError
from mjx_biped.ga.options import GAOptions
from mjx_biped.problem.biped import BipedProblem
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.evaluate import AGGREGATES, Objective
from mjx_biped.problem.protocol import LogOptions, RunSettings
from mjx_biped.problem.toml_text import to_toml
from mjx_biped.sim import controllers, disturbance, model, perturb
from mjx_biped.sim.episode import EpisodeConfig
from mjx_biped.sim.lqr_design import analytic_lqr
from mjx_biped.sim.model import BipedConfig
from mjx_biped.sim.settle import settled_qpos

INITS = ("random", "manual_pd", "analytic_lqr", "file")
START_DRAWS = ("run", "generation")  # fixed for the whole run, or fresh each generation
PUSH_KEYS = {"force": None, "start": 1.0, "length": disturbance.SEED_LENGTH}
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclasses.dataclass(frozen=True)
class Key:
    """One config key: its default (whose type it must have) and a range check (None = ok, else why)."""

    default: Any
    check: Callable[[Any], str | None] | None = None


def _at_least(low):
    return lambda v: None if v >= low else f"must be >= {low}"


def _one_of(valid: Sequence[str]):
    return lambda v: None if v in valid else f"must be one of {', '.join(valid)}"


def _from_dataclass(cls, leave_out: tuple[str, ...] = ()) -> dict[str, Key]:
    return {f.name: Key(f.default) for f in dataclasses.fields(cls) if f.name not in leave_out}


SCHEMA: dict[str, dict[str, Key]] = {
    "run": {
        "name": Key("", lambda v: None if NAME_RE.match(v) else "must be letters, digits, '.', '_', '-'"),
        "seed": Key(0, _at_least(0)),
        "generations": Key(20, _at_least(1)),
        "population": Key(64, _at_least(2)),
    },
    "model": _from_dataclass(BipedConfig),
    "episode": _from_dataclass(EpisodeConfig, leave_out=("record_every",)),  # trajectories: log.record_every
    "disturbance": {"scenarios": Key([[]])},
    # count = K perturbed starts every scenario is scored from (0: the episode's one start), drawn
    # within the half-widths (sim.perturb.StartNoise) from the run seed
    "starts": {
        "count": Key(0, _at_least(0)),
        "draws": Key("run", _one_of(START_DRAWS)),
        **{
            k: Key(v, lambda v: None if 0 <= v < math.inf else "must be a finite half-width >= 0")
            for k, v in dataclasses.asdict(perturb.StartNoise()).items()
        },
    },  # fmt: skip
    "genome": {
        "encoder": Key("pd"),  # the encoder's own options are further keys of [genome]
        "init": Key("random", _one_of(INITS)),
        "init_file": Key(""),
        # 0: every genome is the start genome (a one-generation run evaluates a hand-made controller)
        "init_scale": Key(1.0, lambda v: None if v >= 0 and math.isfinite(v) else "must be finite and >= 0"),
    },
    "fitness": {"name": Key("standing"), "weights": Key({}), "aggregate": Key("mean", _one_of(AGGREGATES))},
    "ga": _from_dataclass(GAOptions),
    "log": {
        "interval": Key(1, _at_least(1)),  # generations per compiled chunk / log point
        "checkpoint_every": Key(10, _at_least(0)),  # 0: only at the end
        "keep_checkpoints": Key(2, _at_least(1)),
        "record_every": Key(10, _at_least(1)),  # steps between the champion logger's trajectory frames
    },
}


def _type_error(key: str, want: Any, v: Any) -> str | None:
    """Why v does not have the type of the default `want` (None if it does)."""
    kinds = {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "an array",
        dict: "a table",
    }
    t = type(want)
    ok = (
        (t is float and isinstance(v, (int, float)) and not isinstance(v, bool))
        or (t is int and isinstance(v, int) and not isinstance(v, bool))
        or (t is not float and t is not int and isinstance(v, t))
    )
    return None if ok else f"{key}: expected {kinds.get(t, t.__name__)}, got {type(v).__name__} {v!r}"


def _validate(raw: dict) -> dict:
    """Every table and key known, typed and in range; returns the config with defaults filled."""
    out = {}
    for table in raw:
        if table not in SCHEMA:
            raise ConfigError(f"{table}: unknown table; valid: {', '.join(SCHEMA)}")
        if not isinstance(raw[table], dict):
            raise ConfigError(f"{table}: expected a table, got {type(raw[table]).__name__}")
    for table, keys in SCHEMA.items():
        given = raw.get(table, {})
        if table == "genome":  # the rest are the encoder's options, checked by the encoder
            out["genome_options"] = {k: v for k, v in given.items() if k not in keys}
            given = {k: v for k, v in given.items() if k in keys}
        for k in given:
            if k not in keys:
                raise ConfigError(f"{table}.{k}: unknown key; valid: {', '.join(keys)}")
        out[table] = {}
        for k, spec in keys.items():
            v = given.get(k, spec.default)
            why = _type_error(f"{table}.{k}", spec.default, v)
            if why:
                raise ConfigError(why)
            v = float(v) if isinstance(spec.default, float) else v
            why = spec.check(v) if spec.check else None
            if why:
                raise ConfigError(f"{table}.{k}: {why}, got {v!r}")
            out[table][k] = v
    return out


def _scenarios(value: list) -> tuple[disturbance.Push, list]:
    """(E, P) pushes from a list of scenarios, each a list of {force, start, length}; zero-padded to the same P."""
    if not value:
        raise ConfigError("disturbance.scenarios: needs at least one scenario (use [[]] for no push)")
    resolved = []
    for i, sc in enumerate(value):
        if not isinstance(sc, list):
            raise ConfigError(f"disturbance.scenarios[{i}]: expected an array of pushes, got {sc!r}")
        pushes = []
        for j, p in enumerate(sc):
            where = f"disturbance.scenarios[{i}][{j}]"
            if not isinstance(p, dict):
                raise ConfigError(f"{where}: expected a table {{force, start, length}}, got {p!r}")
            for k in p:
                if k not in PUSH_KEYS:
                    raise ConfigError(f"{where}.{k}: unknown key; valid: {', '.join(PUSH_KEYS)}")
            full = {k: p.get(k, d) for k, d in PUSH_KEYS.items()}
            for k, v in full.items():
                if v is None:
                    raise ConfigError(f"{where}.{k}: missing")
                why = _type_error(f"{where}.{k}", 0.0, v)
                if why:
                    raise ConfigError(why)
                if not math.isfinite(v) or (k != "force" and v < 0):
                    raise ConfigError(f"{where}.{k}: must be finite{'' if k == 'force' else ' and >= 0'}, got {v!r}")
            pushes.append({k: float(v) for k, v in full.items()})
        resolved.append(pushes)
    width = max(1, max(len(sc) for sc in resolved))
    pad = lambda sc, k: [p[k] for p in sc] + [0.0] * (width - len(sc))  # noqa: E731
    f32 = lambda k: jnp.asarray([pad(sc, k) for sc in resolved], jnp.float32)  # noqa: E731
    return disturbance.Push(f32("force"), f32("start"), f32("length")), resolved


def _encoder_options(name: str, options: dict) -> tuple[Any, dict]:
    """The encoder and its options with the constructor's defaults filled in (None-valued ones left out)."""
    try:
        enc = genome_registry.get(name, **options)
    except (TypeError, ConfigError):  # name the option the encoder does not take, if that is the cause
        cls = genome_registry.REGISTRY.get(name)  # loaded by get() by now
        params = inspect.signature(cls).parameters if cls else {}
        bad = sorted(set(options) - set(params))
        if cls and bad:
            valid = ", ".join([*SCHEMA["genome"], *params])
            raise ConfigError(f"genome.{bad[0]}: unknown key for encoder {name!r}; valid: {valid}") from None
        raise
    params = inspect.signature(type(enc)).parameters
    full = {k: p.default for k, p in params.items() if p.default is not inspect.Parameter.empty}
    full.update(options)
    full = {k: list(v) if isinstance(v, tuple) else v for k, v in full.items() if v is not None}
    return enc, full


@dataclasses.dataclass(frozen=True)
class Experiment:
    """A validated experiment: every object a run needs, and the resolved config it came from."""

    name: str
    seed: int
    generations: int
    population: int
    biped: BipedConfig
    objective: Objective
    scenarios: disturbance.Push  # (E, P)
    # (K, 7) the training starts (None: the episode's own); `.draws`: "run", these throughout, or
    # "generation", K fresh ones each generation (these: the run's evaluation starts)
    starts: perturb.Starts | None
    start_noise: perturb.StartNoise
    encoder: Any  # genomes.Encoder
    encoder_options: dict
    init: str
    init_file: str
    init_scale: float
    ga: GAOptions
    log: LogOptions
    config: dict = dataclasses.field(
        compare=False
    )  # resolved, every default filled (GA options marked quiet: only off their default)

    def toml(self) -> str:
        return to_toml(self.config)

    def fingerprint(self) -> str:
        """A hash of everything that shapes the results except run.generations and [log] (resume may change those)."""
        cfg = {**self.config, "run": {**self.config["run"], "generations": 0}, "log": {}}
        return hashlib.sha256(to_toml(cfg).encode()).hexdigest()

    def settings(self) -> RunSettings:
        """What the run loop reads of this experiment besides its problem."""
        return RunSettings(self.name, self.seed, self.generations, self.population, self.ga, self.log,
                           self.fingerprint(), self.toml())  # fmt: skip

    def problem(self) -> BipedProblem:
        """The biped problem the run loop optimises (`problem.biped`)."""
        return BipedProblem(self)

    def spec(self) -> RunSpec:
        return RunSpec(
            name=self.name,
            seed=self.seed,
            biped=self.biped,
            objective=self.objective,
            scenarios=self.scenarios,
            encoder=self.encoder.name,
            encoder_options=self.encoder_options,
            gene_names=tuple(self.encoder.gene_names),
            starts=self.starts,
        )

    def initial_population(self, key: jax.Array) -> jnp.ndarray:
        """(N, G) genomes: uniform within bounds, or around a controller / genome file."""
        n = self.population
        if self.init == "random":
            return self.encoder.init(key, n)
        return self.encoder.around(key, n, self.start_genome(), self.init_scale)

    def start_genome(self) -> np.ndarray:
        """The genome that `init` seeds the population around (host numpy)."""
        if self.init == "file":
            return load_genome(self.init_file, self.encoder.gene_names)
        if self.init == "manual_pd":
            ctrl = controllers.manual_pd()
        else:
            ctrl = _analytic_lqr(self.biped)
        try:
            return np.asarray(self.encoder.encode(ctrl), np.float32)
        except BipedError as e:
            raise ConfigError(f"genome.init: {self.init} is not in the {self.encoder.name!r} space: {e}") from None


@functools.lru_cache(maxsize=8)
def _analytic_lqr(biped: BipedConfig) -> controllers.Controller:
    """The analytic LQR of a model (`sim.lqr_design`): designed once per process and model (a sweep's
    members, or the same experiment loaded again, share it)."""
    return analytic_lqr(biped)[0]  # (controller, design details)


def load_genome(path: str, gene_names: Sequence[str]) -> np.ndarray:
    """A genome from a champion.json ({"genome": [...], "gene_names": [...]}) or a .npy file."""
    p = Path(path)
    if not path or not p.is_file():
        raise ConfigError(f"genome.init_file: no such file: {path!r}")
    where = f"genome.init_file: {path}"
    try:
        if p.suffix == ".npy":
            g, names = np.load(p, allow_pickle=False), None
        else:
            doc = json.loads(p.read_text())
            g, names = np.asarray(doc["genome"], np.float64), doc.get("gene_names")
    except (ValueError, KeyError, TypeError, AttributeError, EOFError, OSError) as e:
        raise ConfigError(f"{where}: not a genome file ({type(e).__name__}: {e})") from None
    if not isinstance(g, np.ndarray):  # np.load gives an archive for an .npz, whatever its name
        g.close()
        raise ConfigError(f"{where}: not a genome file (an .npz archive, not a single .npy array)")
    if g.dtype.kind not in "biuf":
        raise ConfigError(f"{where}: expected numeric genes, got dtype {g.dtype}")
    if g.shape != (len(gene_names),) or not np.all(np.isfinite(g)):
        raise ConfigError(f"{where}: expected {len(gene_names)} finite genes, got shape {g.shape}")
    if names is not None and (not isinstance(names, list) or not all(isinstance(n, str) for n in names)):
        raise ConfigError(f"{where}: gene_names: expected a list of strings, got {names!r}")
    if names is not None and names != list(gene_names):
        raise ConfigError(f"{where}: gene names differ from the encoder's")
    return g.astype(np.float32)


def parse_overrides(pairs: Sequence[str]) -> list[tuple[list[str], Any]]:
    """`a.b=value` strings -> (path, value); value parsed as TOML, else kept as a string."""
    out = []
    for pair in pairs:
        key, sep, text = pair.partition("=")
        path = key.strip().split(".")
        if not sep or len(path) < 2 or not all(path):
            raise ConfigError(f"--set {pair!r}: expected table.key=value (e.g. ga.elitism=4)")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out.append((path, value))
    return out


def apply_overrides(raw: dict, overrides: Sequence[tuple[list[str], Any]]) -> dict:
    raw = copy.deepcopy(raw)
    for path, value in overrides:
        node = raw
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {'.'.join(path)}: {part} is not a table")
        node[path[-1]] = value
    return raw


def resolve(raw: dict, name: str = "experiment") -> Experiment:
    """Validate a raw config dict and build the experiment; `name` is the default run.name. A file
    with `problem = "toy"` is a toy experiment (`problem.toy`); the default is the biped."""
    kind = raw.get("problem", "biped")
    if kind == "toy":
        from mjx_biped.problem import toy

        return toy.resolve(raw, name)
    if kind != "biped":
        raise ConfigError(f"problem: {kind!r}; valid: biped, toy")
    raw = {k: v for k, v in raw.items() if k != "problem"}
    raw = {**raw, "run": {"name": name, **raw.get("run", {})}} if isinstance(raw.get("run", {}), dict) else raw
    cfg = _validate(raw)
    options = cfg.pop("genome_options")
    run, g, f, lg = cfg["run"], cfg["genome"], cfg["fitness"], cfg["log"]
    biped = BipedConfig(**cfg["model"])
    episode = EpisodeConfig(**cfg["episode"])
    scenarios, cfg["disturbance"]["scenarios"] = _scenarios(cfg["disturbance"]["scenarios"])
    st = cfg["starts"]
    noise = perturb.StartNoise(**{k: st[k] for k in ("angles", "pitch", "height", "rates")})
    starts = None
    if st["count"]:
        settled = settled_qpos(model.native_model(biped)) if episode.start == "settled" else ()
        base = perturb.start_pose(settled, episode.start)
        starts = perturb.training_starts(base, noise, st["count"], run["seed"], st["draws"])
    encoder, options = _encoder_options(g["encoder"], options)
    g.update(options)
    for k, v in f["weights"].items():
        why = _type_error(f"fitness.weights.{k}", 0.0, v)
        if why or not math.isfinite(v):
            raise ConfigError(why or f"fitness.weights.{k}: must be finite, got {v!r}")
    fit = fitness_registry.get(f["name"], f["weights"])
    f["weights"] = dict(fit.weights)
    ga = GAOptions(**cfg["ga"])
    ga.check_population(run["population"])
    cfg["ga"] = GAOptions.recorded(cfg["ga"])
    if g["init"] == "file" and not g["init_file"]:
        raise ConfigError('genome.init_file: needed when genome.init = "file"')
    if lg["checkpoint_every"] % lg["interval"]:
        raise ConfigError(
            f"log.checkpoint_every: must be a multiple of log.interval ({lg['interval']}), got {lg['checkpoint_every']}"
        )
    exp = Experiment(
        name=run["name"],
        seed=run["seed"],
        generations=run["generations"],
        population=run["population"],
        biped=biped,
        objective=Objective(episode, fit, f["aggregate"]),
        scenarios=scenarios,
        starts=starts,
        start_noise=noise,
        encoder=encoder,
        encoder_options=options,
        init=g["init"],
        init_file=g["init_file"],
        init_scale=g["init_scale"],
        ga=ga,
        log=LogOptions(**lg),
        config=cfg,
    )
    if exp.init != "random":
        exp.start_genome()  # a missing file or a controller outside the space fails now, not mid-run
    return exp


def warnings_for(exp: Experiment) -> list[str]:
    """One-line warnings about a valid experiment that cannot do what it is for (rank genomes)."""
    if not isinstance(exp, Experiment):  # a toy: nothing to warn about
        return []
    pushes = [p for sc in exp.config["disturbance"]["scenarios"] for p in sc]
    if exp.objective.fitness.needs_push and not any(p["force"] and p["length"] for p in pushes):
        return [
            f"disturbance.scenarios: no scenario pushes the biped, and the {exp.objective.fitness.name!r} fitness "
            "scores every controller that keeps it standing at rest alike: it cannot rank them (add a push)"
        ]
    return []


def load(path: str | Path, overrides: Sequence[str] = ()) -> Experiment:
    """Read, override, validate and resolve an experiment file; its `warnings_for` go to stderr."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{path}: no such experiment file")
    try:
        raw = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: damaged TOML: {e}") from None
    exp = resolve(apply_overrides(raw, parse_overrides(overrides)), name=p.stem)
    for w in warnings_for(exp):
        print(f"warning: {w}", file=sys.stderr)
    return exp
