"""Sweep files: a base experiment, overrides for every member ([set]), and what varies between them.

    base = "stand_ga_pd.toml"              # relative to the sweep file (required)
    name = "sweep_stand_ga_pd"             # default: the file's stem
    out = "results/sweeps/x"               # default: results/sweeps/<name>
    target = -0.00073                      # a fitness level the report times
    seeds = [0, 1]                         # a grid over run.seed
    [set]  "run.generations" = 50          # every member
    [grid] "ga.mutation_scale" = [0.5, 1]  # every combination, in file order, last key fastest
    [zip]  "fitness.weights.time" = [...]  # lists of one length, varied together

Members are seeds x grid x zip (seeds outermost), each a resolved `Experiment` named
`<name>.m000`, ... Everything is checked before anything runs: a problem is a one-line
`ConfigError` naming the sweep file and the key (and the member, for an experiment that fails).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from mjx_biped.errors import BipedError, ConfigError
from mjx_biped.problem import experiment
from mjx_biped.problem.experiment import Experiment

TOP_KEYS = ("base", "name", "out", "target", "seeds", "set", "grid", "zip")
MAX_MEMBERS = 10_000
OUT_ROOT = Path("results/sweeps")
SEED_KEY = "run.seed"
# deeper than any experiment value (scenarios are 3 levels); bounds recursion on odd files
MAX_DEPTH = 16
Fail = Callable[[str], NoReturn]  # raises ConfigError("<sweep file>: <message>")


@dataclasses.dataclass(frozen=True)
class Member:
    """One run of the sweep: its varied keys (grid, zip, seeds; in order) and its resolved experiment."""

    index: int
    name: str  # f"m{index:03d}": its run folder under the sweep's out
    overrides: dict
    experiment: Experiment


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A validated sweep file: where it came from, where its runs go, and its members."""

    name: str
    path: Path
    base: Path
    out: Path
    target: float | None
    fixed: dict  # the [set] overrides
    members: tuple[Member, ...]


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_text(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_text(x)}" for k, x in v.items()) + "}"
    return str(v)  # numbers, TOML dates and times


def show(v: Any, limit: int = 80) -> str:
    """A value as TOML would write it (inf, nan; strings quoted), cut to about `limit` characters."""
    text = _text(v) if _depth(v) <= MAX_DEPTH else "<nested too deeply>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe(overrides: dict) -> str:
    """`k=v, k=v`: a member's varied keys, short enough for a table cell or a legend."""
    return ", ".join(f"{k}={show(v, 40)}" for k, v in overrides.items())


def _one_line(text: str) -> str:
    return text.replace("\r", "\\r").replace("\n", "\\n")


def _depth(v: Any, level: int = 0) -> int:
    """Nesting depth of lists/tables, counting no further than MAX_DEPTH + 1."""
    if level > MAX_DEPTH or not isinstance(v, (list, dict)):
        return level
    items = v.values() if isinstance(v, dict) else v
    return max((_depth(x, level + 1) for x in items), default=level + 1)


def read_toml(path: Path, what: str) -> dict:
    """The TOML document at `path`; a missing file, non-UTF-8 text or damaged TOML is a ConfigError."""
    if not path.is_file():
        raise ConfigError(f"{path}: no such {what} file")
    try:
        text = path.read_bytes().decode("utf-8")
        return tomllib.loads(text)
    except UnicodeDecodeError as e:
        raise ConfigError(_one_line(f"{path}: not UTF-8 text: {e}")) from None
    except (tomllib.TOMLDecodeError, RecursionError) as e:  # RecursionError: arrays nested thousands deep
        raise ConfigError(_one_line(f"{path}: damaged TOML: {e or 'nested too deeply'}")) from None
    except OSError as e:
        raise ConfigError(_one_line(f"{path}: cannot read: {e}")) from None


def _flatten(section: str, table: Any, fail: Fail, leaf_list: bool) -> dict[str, Any]:
    """{dotted key: value} of a [set]/[grid]/[zip] table, nested tables merged key by key; for the
    grid and zip a leaf must be a non-empty list of candidates."""
    if not isinstance(table, dict):
        fail(f"{section}: expected a table of dotted keys, got {show(table)}")
    out: dict[str, Any] = {}

    def walk(prefix: tuple[str, ...], node: dict) -> None:
        if len(prefix) > MAX_DEPTH:
            fail(f"{section}.{'.'.join(prefix)}: nested too deeply")
        for k, v in node.items():
            if isinstance(v, dict):
                walk((*prefix, k), v)
                continue
            key = ".".join((*prefix, k))
            where = f"{section}.{key}"
            parts = key.split(".")
            if len(parts) < 2 or not all(parts):
                fail(f"{where}: expected a dotted key table.key (e.g. ga.elitism)")
            if key in out:  # the same key quoted ("ga.elitism") and as a nested table ([x.ga] elitism)
                fail(f"{where}: given twice")
            if _depth(v) > MAX_DEPTH:
                fail(f"{where}: nested too deeply")
            if leaf_list and not (isinstance(v, list) and v):
                fail(f"{where}: expected a non-empty array of values, got {show(v)}")
            out[key] = v

    walk((), table)
    return out


def _canon(v: Any) -> Any:
    """A hashable form under which values that resolve alike compare equal (1 and 1.0; nan and nan)."""
    if isinstance(v, bool):
        return ("bool", v)
    if isinstance(v, (int, float)):
        return ("num", repr(float(v)))
    if isinstance(v, list):
        return ("list", tuple(_canon(x) for x in v))
    if isinstance(v, dict):
        return ("table", tuple(sorted((k, _canon(x)) for k, x in v.items())))
    return (type(v).__name__, repr(v))


def _no_repeats(where: str, values: list, fail: Fail) -> None:
    seen: dict[Any, int] = {}
    for i, v in enumerate(values):
        j = seen.setdefault(_canon(v), i)
        if j != i:
            fail(f"{where}: duplicate value {show(v)} (entries {j} and {i})")


def _check_keys(labelled: list[tuple[str, str]], name: str, fail: Fail) -> None:
    """No key in two places (or one inside another: one would replace the other), and no run.name."""
    split = [(label, key.split(".")) for label, key in labelled]
    for label, parts in split:
        if parts[:2] == ["run", "name"]:
            fail(f"{label}: run.name cannot be set or varied: members are named by the sweep ({name}.m000, ...)")
    for (la, a), (lb, b) in itertools.combinations(split, 2):
        if a == b:
            fail(f"{lb}: also given as {la} (a key may be in only one of set, grid, zip, seeds)")
        if a[: len(b)] == b or b[: len(a)] == a:
            fail(f"{lb}: overlaps {la} (one would replace the other)")


def _header(doc: dict, path: Path, fail: Fail) -> tuple[Path, str, str, float | None]:
    """base (resolved against the sweep file's folder), name, out and target, checked."""
    for k in doc:
        if k not in TOP_KEYS:
            fail(f"{k}: unknown key; valid: {', '.join(TOP_KEYS)}")
    if "base" not in doc:
        fail("base: missing (the base experiment file, relative to the sweep file)")
    if not isinstance(doc["base"], str) or not doc["base"]:
        fail(f"base: expected a path (a string), got {show(doc['base'])}")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not experiment.NAME_RE.match(name):
        why = "the file's stem " if "name" not in doc else ""
        fail(f"name: {why}{show(name)} is not a run name: letters, digits, '.', '_', '-' (set name = \"...\")")
    out = doc.get("out", str(OUT_ROOT / name))
    if not isinstance(out, str) or not out:
        fail(f"out: expected a directory (a string), got {show(out)}")
    target = doc.get("target")
    if target is not None:
        if isinstance(target, bool) or not isinstance(target, (int, float)):
            fail(f"target: expected a number, got {show(target)}")
        if not math.isfinite(target):
            fail(f"target: must be finite, got {show(target)}")
        target = float(target)
    # lexically normalised (experiments/sweeps/../x.toml -> experiments/x.toml): it is shown in reports
    return Path(os.path.normpath(path.parent / doc["base"])), name, out, target


def _axes(
    doc: dict, name: str, fail: Fail, sets: Sequence[tuple[list[str], Any]] = ()
) -> tuple[dict, list[tuple[str, str, list]], list[dict]]:
    """[set] (then the command's `sets`, which replace a [set] key of the same name) as {key: value};
    seeds and grid as (label, key, candidates), seeds first; zip as its rows."""
    fixed = _flatten("set", doc.get("set", {}), fail, leaf_list=False)
    given = {".".join(p): v for p, v in sets}
    fixed = {k: v for k, v in fixed.items() if k not in given} | given
    grid = _flatten("grid", doc.get("grid", {}), fail, leaf_list=True)
    zipped = _flatten("zip", doc.get("zip", {}), fail, leaf_list=True)
    varied: list[tuple[str, str, list]] = []
    if "seeds" in doc:
        seeds = doc["seeds"]
        if not (isinstance(seeds, list) and seeds) or _depth(seeds) > MAX_DEPTH:
            fail(f"seeds: expected a non-empty array of values, got {show(seeds)}")
        varied.append(("seeds", SEED_KEY, seeds))
    varied += [(f"grid.{k}", k, v) for k, v in grid.items()]
    labelled = [(f"--set {k}" if k in given else f"set.{k}", k) for k in fixed]
    labelled += [(lab, k) for lab, k, _ in varied] + [(f"zip.{k}", k) for k in zipped]
    _check_keys(labelled, name, fail)
    for label, _, values in varied:
        _no_repeats(label, values, fail)
    lengths = list(zipped.items())
    for (k1, v1), (k2, v2) in itertools.combinations(lengths, 2):
        if len(v1) != len(v2):
            fail(f"zip: zip.{k1} has {len(v1)} values but zip.{k2} has {len(v2)}; zip lists must have one length")
    rows = [dict(zip(zipped, r, strict=True)) for r in zip(*zipped.values(), strict=True)] if zipped else [{}]
    _no_repeats(f"zip ({', '.join(zipped)})", [list(r.values()) for r in rows], fail)
    counts = [len(v) for *_, v in varied] + [len(rows)]
    if math.prod(counts) > MAX_MEMBERS:
        fail(f"{math.prod(counts)} members ({' x '.join(map(str, counts))}); at most {MAX_MEMBERS}")
    return fixed, varied, rows


def load(path: str | Path, out: str | Path | None = None, sets: Sequence[tuple[list[str], Any]] = ()) -> Sweep:
    """Read and check a sweep file and resolve every member's experiment; `out` replaces the file's out,
    `sets` (`experiment.parse_overrides` pairs, the command's --set) are added to its [set].
    Experiment warnings go to stderr, once each (with how many members they concern)."""
    path = Path(path)

    def fail(msg: str) -> NoReturn:
        raise ConfigError(_one_line(f"{path}: {msg}"))

    doc = read_toml(path, "sweep")
    base, name, file_out, target = _header(doc, path, fail)
    fixed, varied, rows = _axes(doc, name, fail, sets)  # every sweep-level check before the first member resolves
    try:
        raw = read_toml(base, "experiment")
    except ConfigError as e:
        fail(f"base: {e}")
    try:
        raw = experiment.apply_overrides(raw, [(k.split("."), v) for k, v in fixed.items()])
    except ConfigError as e:
        fail(f"set: {str(e).removeprefix('--set ')}")
    members, warned = [], {}
    for i, combo in enumerate(itertools.product(*[v for *_, v in varied], rows)):
        overrides = {k: v for (_, k, _), v in zip(varied, combo[:-1], strict=True)} | combo[-1]
        member = f"m{i:03d}"
        run_name = f"{name}.{member}"
        try:
            pairs = [(k.split("."), v) for k, v in overrides.items()] + [(["run", "name"], run_name)]
            exp = experiment.resolve(experiment.apply_overrides(raw, pairs), name=run_name)
        except BipedError as e:  # an encoder's own checks may raise other BipedErrors than ConfigError
            shown = f" ({describe(overrides)})" if overrides else ""
            fail(f"member {member}{shown}: {str(e).removeprefix('--set ')}")
        for w in experiment.warnings_for(exp):
            warned[w] = warned.get(w, 0) + 1
        members.append(Member(i, member, overrides, exp))
    for w, n in warned.items():
        print(_one_line(f"warning: {path}: {w} ({n} of {len(members)} members)"), file=sys.stderr)
    return Sweep(name, path, base, Path(file_out if out is None else out), target, fixed, tuple(members))
