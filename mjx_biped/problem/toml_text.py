"""Resolved configs written back as TOML text (what a run's config.toml holds; round-trips through tomllib)."""

from __future__ import annotations

import json
import math
import re
from typing import Any

from mjx_biped.errors import ConfigError


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise ConfigError(f"config value {v!r}: not representable in TOML")


def _key(k: str) -> str:
    return k if re.match(r"^[A-Za-z0-9_-]+$", k) else json.dumps(k)


def to_toml(cfg: dict) -> str:
    """A config dict of tables (after any top-level values) as TOML text (round-trips through tomllib)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in cfg.items() if not isinstance(v, dict)]
    lines += [""] if lines else []
    for table, keys in ((t, k) for t, k in cfg.items() if isinstance(k, dict)):
        lines.append(f"[{table}]")
        lines += [f"{_key(k)} = {_value(v)}" for k, v in keys.items()]
        lines.append("")
    return "\n".join(lines)
