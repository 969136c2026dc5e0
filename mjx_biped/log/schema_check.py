"""A validator for the subset of JSON Schema that the vendored schemas use.

Keywords checked: type (one or a list), properties, required, items, additionalProperties,
minimum, maximum, oneOf, const, enum, contentEncoding (base64). Annotations (title,
description, $comment) are ignored; any other keyword is an error, so no constraint is
skipped silently. `strict` also rejects properties a schema does not declare (JSON Schema
allows them; here they are typos).
"""

from __future__ import annotations

import base64
import binascii
from typing import Any

from mjx_biped.errors import LogError
from mjx_biped.log import layout

_ANNOTATIONS = {"title", "description", "$comment"}
_KEYWORDS = {"type", "properties", "required", "items", "additionalProperties", "minimum", "maximum",
             "oneOf", "const", "enum", "contentEncoding"} | _ANNOTATIONS  # fmt: skip
_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "null": lambda v: v is None,
}


def _same(a: Any, b: Any) -> bool:
    # JSON equality: true is not 1
    return type(a) is type(b) and a == b if isinstance(a, bool) or isinstance(b, bool) else a == b


def errors(value: Any, schema: dict, path: str = "$", strict: bool = True) -> list[str]:
    """Every violation of `schema` by `value`, as 'path: problem' lines (empty: valid)."""
    out: list[str] = []
    unknown = set(schema) - _KEYWORDS
    if unknown:
        raise ValueError(f"schema at {path}: unsupported keyword(s) {sorted(unknown)}")
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[t](value) for t in types):
            return [f"{path}: expected {' or '.join(types)}, got {type(value).__name__}"]
    if "const" in schema and not _same(value, schema["const"]):
        out.append(f"{path}: expected {schema['const']!r}, got {value!r}")
    if "enum" in schema and not any(_same(value, e) for e in schema["enum"]):
        out.append(f"{path}: {value!r} is not one of {schema['enum']}")
    if "oneOf" in schema:
        matches = sum(not errors(value, s, path, strict) for s in schema["oneOf"])
        if matches != 1:
            out.append(f"{path}: matches {matches} of the oneOf alternatives, not exactly one")
    if _TYPES["number"](value):
        if "minimum" in schema and value < schema["minimum"]:
            out.append(f"{path}: {value} < minimum {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            out.append(f"{path}: {value} > maximum {schema['maximum']}")
    if isinstance(value, str) and schema.get("contentEncoding") == "base64":
        try:
            base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError):
            out.append(f"{path}: not valid base64")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        out += [f"{path}: missing required property {k!r}" for k in schema.get("required", []) if k not in value]
        extra = schema.get("additionalProperties")
        for k, v in value.items():
            if k in props:
                out += errors(v, props[k], f"{path}.{k}", strict)
            elif isinstance(extra, dict):
                out += errors(v, extra, f"{path}.{k}", strict)
            elif extra is not True and (extra is False or strict):
                out.append(f"{path}: property {k!r} is not in the schema")
    if isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            out += errors(v, schema["items"], f"{path}[{i}]", strict)
    return out


def check(value: Any, schema_name: str, strict: bool = True) -> None:
    """Raise LogError listing the first violations of the vendored schema `schema_name`."""
    found = errors(value, layout.schema(schema_name), "$", strict)
    if found:
        more = f" (and {len(found) - 5} more)" if len(found) > 5 else ""
        raise LogError(f"{schema_name}: " + "; ".join(found[:5]) + more)
