"""The schemas a log embeds: the vendored ones with every map's keys declared, for viewers.

The vendored schemas (`layout.schema`) describe maps (fitness `terms`, population `stats`,
`metrics`, trajectory `fields`) by `additionalProperties` alone, which the readers validate
with. Foxglove Studio and Lichtblick ignore `additionalProperties`, so a map's keys would be
missing from their message paths and could not be plotted. The writer therefore embeds, per
run, the vendored schema with each map's keys also declared in `properties` (each with the
map's value schema; `required` and `additionalProperties` unchanged), so a message valid for
the vendored schema is valid for the embedded one and the other way round. The keys: term
names from the run's fitness weights, the GA's statistics (`stats_keys`), every `Metrics`
field, every logged `Trajectory` field; the gait metrics are declared in the vendored schema.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from typing import Any

from mjx_biped.errors import LogError
from mjx_biped.log import layout
from mjx_biped.log.frames import TRAJECTORY_FIELDS
from mjx_biped.problem.history import TIMING
from mjx_biped.sim.episode import Metrics

METRICS = tuple(Metrics.__dataclass_fields__)

# `history.stats_columns` (with a reproduction check), in its order, then `History.extend`'s
# timing columns: the `ChampionRecord.stats` a run hands its loggers (tests hold them together)
_STATS_HEAD = ("generation", "fitness_best", "fitness_mean", "fitness_std", "invalid", "best_ever")
_STATS_RESIM = ("fitness_resim", "reproduces", "sigma_mean", "diversity", "on_bound", "evaluated")
_TERM_STATS = ("champion", "resim", "mean", "std")


def stats_keys(terms: Sequence[str]) -> tuple[str, ...]:
    """Every key of a run's `ChampionRecord.stats` whose fitness has the terms `terms`."""
    per_term = tuple(f"{t}_{s}" for t in terms for s in _TERM_STATS)
    return (*_STATS_HEAD, *_STATS_RESIM, *per_term, *TIMING)


def map_keys(weights: Mapping[str, float]) -> dict[str, tuple[str, ...]]:
    """{path of a map in our schemas ("." between names): its keys} for a fitness of `weights`
    (`Fitness.weights`: every term it reports, and more)."""
    terms = tuple(weights)
    return {"terms": terms, "stats": stats_keys(terms), "metrics": METRICS, "fields": TRAJECTORY_FIELDS}


def specialized(schema: dict, keys: Mapping[str, Sequence[str]], path: str = "") -> dict:
    """A copy of `schema` with the keys of each map (an object schema with an
    `additionalProperties` schema) at path p declared as `keys[p]`; LogError for a map whose
    keys are unknown (a schema gained a map the writer cannot declare)."""
    out = copy.deepcopy(schema)
    _declare(out, keys, path)
    return out


def _declare(schema: Any, keys: Mapping[str, Sequence[str]], path: str) -> None:
    if not isinstance(schema, dict):
        return
    extra = schema.get("additionalProperties")
    if schema.get("type") == "object" and isinstance(extra, dict):
        if path not in keys:
            raise LogError(f"schema {schema.get('title', '')!r}: map {path or '$'} has no known keys to declare")
        props = schema.setdefault("properties", {})
        for k in keys[path]:
            props.setdefault(k, copy.deepcopy(extra))
        _declare(extra, keys, f"{path}.*")  # maps in maps: none so far, but they would need it too
    for name, sub in (schema.get("properties") or {}).items():
        _declare(sub, keys, f"{path}.{name}" if path else name)
    if isinstance(schema.get("items"), dict):
        _declare(schema["items"], keys, f"{path}[]")


def schema_texts(weights: Mapping[str, float]) -> dict[str, str]:
    """{schema name: the text a log of a fitness of `weights` embeds} for every topic's schema:
    the vendored text where the schema has no maps, else the specialized schema as JSON."""
    keys, out = map_keys(weights), {}
    for name in dict.fromkeys(layout.SCHEMAS.values()):
        vendored = layout.schema(name)
        spec = specialized(vendored, keys)
        out[name] = layout.schema_text(name) if spec == vendored else json.dumps(spec, indent=2) + "\n"
    return out


def undeclared(value: Any, schema: dict, path: str = "$") -> list[str]:
    """Paths of the keys of `value` (a message as written) that `schema` does not list in the
    `properties` of their object schema: what a viewer would not show."""
    out: list[str] = []
    if isinstance(value, dict) and schema.get("type") == "object":
        props = schema.get("properties") or {}
        for k, v in value.items():
            if k in props:
                out += undeclared(v, props[k], f"{path}.{k}")
            else:
                out.append(f"{path}.{k}")
    elif isinstance(value, list) and isinstance(schema.get("items"), dict):
        items = schema["items"]
        if items.get("type") in ("object", "array"):  # lists of scalars have no keys: not walked
            for i, v in enumerate(value):
                out += undeclared(v, items, f"{path}[{i}]")
    return out
