"""A campaign's plan (experiments/campaign/plan.toml): its sweeps, the scale, the figures, the budgets.

[campaign]  name, jobs (sweeps at once), min_start_s (a sweep starts only with this much box
            left), grace_s (SIGINT to exit), pack_s (kept for packing), figure_share (of a box),
            state_budget_mib (the packed state's most), allow_setting_change, sets (for every sweep)
[[sweep]]   name, file (a sweep TOML, relative to the plan), estimate_s (device seconds, a prior),
            state_mib (its checkpoints packed while it runs, a prior)
[[figure]]  name, argv ({python}, {repo}, {dir}: a fresh folder), result (JSON file in {dir}), estimate_s
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from pathlib import Path

from mjx_biped.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[3]
# the code the figures measure: a change in any of these files makes every figure "not yet measured"
CODE_FOLDERS = ("mjx_biped", "genomes", "fitness", "experiments")
CODE_SUFFIXES = (".py", ".toml", ".json", ".sh")
NOT_CODE = ("mjx_biped/tools/campaign/", "experiments/campaign")  # the campaign's own files measure nothing


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    name: str
    file: Path
    estimate_s: float
    state_mib: float  # its checkpoints packed, while it is not complete (a prior: the budget's unit)


@dataclasses.dataclass(frozen=True)
class FigurePlan:
    name: str
    argv: tuple[str, ...]
    result: str
    estimate_s: float


@dataclasses.dataclass(frozen=True)
class Plan:
    path: Path
    name: str
    sweeps: tuple[SweepPlan, ...]
    figures: tuple[FigurePlan, ...]
    sets: tuple[str, ...] = ()
    jobs: int = 2
    min_start_s: float = 120.0
    grace_s: float = 45.0
    pack_s: float = 20.0
    figure_share: float = 0.5
    state_budget_mib: float = 2.0
    allow_setting_change: bool = True


def _get(table: dict, key: str, kind: type | tuple[type, ...], where: str, default=None):
    if key not in table:
        if default is None:
            raise ConfigError(f"{where}: {key} is missing")
        return default
    v = table[key]
    if isinstance(v, bool) and kind is not bool or not isinstance(v, kind):
        raise ConfigError(f"{where}: {key}: expected {getattr(kind, '__name__', kind)}, got {v!r}")
    return v


def load(path: str | Path) -> Plan:
    """The plan at `path`; anything missing or malformed is a one-line ConfigError."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the plan ({e.strerror})") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"{path}: not a TOML plan ({' '.join(str(e).split())})") from None
    c = doc.get("campaign", {})
    w = f"{path} [campaign]"
    num = (int, float)
    sweeps = []
    for i, s in enumerate(doc.get("sweep", [])):
        ws = f"{path} [[sweep]] {i + 1}"
        file = (path.parent / _get(s, "file", str, ws)).resolve()
        if not file.is_file():
            raise ConfigError(f"{ws}: no sweep file {file}")
        sweeps.append(SweepPlan(_get(s, "name", str, ws), file, float(_get(s, "estimate_s", num, ws, 600.0)),
                                float(_get(s, "state_mib", num, ws, 1.0))))  # fmt: skip
    figures = []
    for i, f in enumerate(doc.get("figure", [])):
        wf = f"{path} [[figure]] {i + 1}"
        argv = _get(f, "argv", list, wf)
        if not argv or not all(isinstance(a, str) for a in argv):
            raise ConfigError(f"{wf}: argv: expected a list of strings")
        figures.append(FigurePlan(_get(f, "name", str, wf), tuple(argv), _get(f, "result", str, wf),
                                  float(_get(f, "estimate_s", num, wf))))  # fmt: skip
    names = [s.name for s in sweeps] + [f.name for f in figures]
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: sweep and figure names must be distinct, got {names}")
    sets = _get(c, "sets", list, w, [])
    plan = Plan(path, _get(c, "name", str, w, path.stem), tuple(sweeps), tuple(figures), tuple(map(str, sets)),
                int(_get(c, "jobs", int, w, 2)), float(_get(c, "min_start_s", num, w, 120.0)),
                float(_get(c, "grace_s", num, w, 45.0)), float(_get(c, "pack_s", num, w, 20.0)),
                float(_get(c, "figure_share", num, w, 0.5)), float(_get(c, "state_budget_mib", num, w, 2.0)),
                bool(_get(c, "allow_setting_change", bool, w, True)))  # fmt: skip
    if plan.jobs < 1 or not 0 <= plan.figure_share <= 1 or plan.state_budget_mib <= 0:
        raise ConfigError(f"{w}: jobs >= 1, 0 <= figure_share <= 1 and state_budget_mib > 0 are required")
    return plan


def code_digest(root: Path = REPO) -> str:
    """sha256 (16 hex digits) of the code the figures measure (`CODE_FOLDERS`, `CODE_SUFFIXES`)."""
    h = hashlib.sha256()
    for folder in CODE_FOLDERS:
        for p in sorted((root / folder).rglob("*")):
            rel = p.relative_to(root).as_posix()
            if (
                p.suffix in CODE_SUFFIXES
                and p.is_file()
                and "__pycache__" not in p.parts
                and not rel.startswith(NOT_CODE)
            ):
                h.update(rel.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:16]
