"""Schema checks: messages against JSON Schemas (`jsonschema`), schemas against what viewers parse.

`errors`/`check` validate with `jsonschema` (Draft 2020-12, which the vendored schemas are
written for), asserting `contentEncoding: base64` (an annotation only in the standard),
counting only JSON integers (not 1.0) as `integer`, and with `strict` rejecting properties a
schema does not declare (JSON Schema allows them; here they are typos): every object schema
without `additionalProperties` gets `false`.

`viewer_problems` is the rule of the JSON-Schema parser of Foxglove Studio and Lichtblick
(`packages/mcap-support/src/parseJsonSchema.ts`): a topic whose schema breaks it is dropped;
for an embedded schema, also a map whose keys it does not declare (viewers would not list them).
"""

from __future__ import annotations

import base64
import binascii
import functools
import json
from collections.abc import Iterator
from typing import Any

import jsonschema
from jsonschema import Draft202012Validator

from mjx_biped.errors import LogError
from mjx_biped.log import layout


def _base64(validator, encoding, value, schema) -> Iterator[jsonschema.ValidationError]:
    if encoding == "base64" and isinstance(value, str):
        try:
            base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError):
            yield jsonschema.ValidationError("not valid base64")


# JSON Schema counts 1.0 as an integer; our integers (shapes, counts, generations) are written as ints
_TYPES = Draft202012Validator.TYPE_CHECKER.redefine(
    "integer", lambda _checker, v: isinstance(v, int) and not isinstance(v, bool)
)
_Validator = jsonschema.validators.extend(Draft202012Validator, {"contentEncoding": _base64}, type_checker=_TYPES)


_SCHEMA_KEYS = ("items", "additionalProperties", "contains", "not", "if", "then", "else")
_SCHEMA_LISTS = ("oneOf", "anyOf", "allOf", "prefixItems")


def _closed(schema: Any) -> Any:
    """A copy of `schema` whose object schemas without additionalProperties forbid extra keys."""
    if not isinstance(schema, dict):
        return schema
    out = dict(schema)
    if isinstance(schema.get("properties"), dict):
        out["properties"] = {k: _closed(v) for k, v in schema["properties"].items()}
        out.setdefault("additionalProperties", False)
    for k in _SCHEMA_KEYS:
        if isinstance(schema.get(k), dict):
            out[k] = _closed(schema[k])
    for k in _SCHEMA_LISTS:
        if isinstance(schema.get(k), list):
            out[k] = [_closed(s) for s in schema[k]]
    return out


@functools.lru_cache(maxsize=64)
def _validator(text: str, strict: bool) -> Any:
    # keyed by the schema's text: the vendored schemas are shared dicts, never mutated here
    schema = json.loads(text)
    Draft202012Validator.check_schema(schema)
    return _Validator(_closed(schema) if strict else schema)


def errors(value: Any, schema: dict, path: str = "$", strict: bool = True) -> list[str]:
    """Every violation of `schema` by `value`, as 'path: problem (keyword)' lines (empty: valid)."""
    v = _validator(json.dumps(schema, sort_keys=True), strict)
    found = sorted(v.iter_errors(value), key=lambda e: (list(map(str, e.absolute_path)), e.message))
    return [f"{path}{e.json_path[1:]}: {e.message} ({e.validator})" for e in found]


def check(value: Any, schema_name: str, strict: bool = True, fmt: str = layout.FORMAT) -> None:
    """Raise LogError listing the first violations of the vendored schema `schema_name`."""
    found = errors(value, layout.schema(schema_name, fmt), "$", strict)
    if found:
        more = f" (and {len(found) - 5} more)" if len(found) > 5 else ""
        raise LogError(f"{schema_name}: " + "; ".join(found[:5]) + more)


# ---- what Foxglove Studio / Lichtblick accept ----

_SCALARS = {"boolean", "string", "number", "integer"}
_UNIONS = ("anyOf", "allOf", "not", "if", "$ref", "patternProperties")


def viewer_problems(schema: dict, path: str = "$", embedded: bool = False) -> list[str]:
    """Why the viewers' parser would reject `schema` (empty: accepted): every object schema
    has `type: "object"` and `properties`; every property is single-typed (one `type` string,
    no `null`), or a `oneOf` of numeric `const`s (an enum); no `anyOf`/`allOf`/`$ref` unions;
    `contentEncoding` only `base64`, and not on array items; array items are scalars or objects,
    never arrays. `additionalProperties` maps are held to the same rule. `embedded` (a schema a
    log embeds, which viewers show): also a map described by `additionalProperties` alone, with
    no key declared in `properties`, since viewers would list none of its keys."""
    out: list[str] = []
    if schema.get("type") != "object":
        return [f'{path}: expected type "object", got {json.dumps(schema.get("type"))}']
    if not isinstance(schema.get("properties"), dict):
        out.append(f'{path}: an object schema needs "properties" (an object; may be empty)')
    fields = dict(schema.get("properties") or {})
    extra = schema.get("additionalProperties")
    if isinstance(extra, dict):
        if embedded and not fields:
            out.append(f"{path}: a map with only additionalProperties, which viewers ignore: declare its keys")
        fields["*"] = extra  # ignored by the viewers (undeclared fields), kept to the same rule
    for name, field in fields.items():
        out += _field_problems(field, f"{path}.{name}", embedded)
    return out


def _field_problems(field: Any, where: str, embedded: bool) -> list[str]:
    if not isinstance(field, dict):
        return [f"{where}: a field schema must be an object"]
    unions = [k for k in _UNIONS if k in field]
    if unions:
        return [f"{where}: {', '.join(unions)} is not supported (union or reference)"]
    if "oneOf" in field:
        alts = field["oneOf"]
        if not isinstance(alts, list) or not all(isinstance(a, dict) and _number(a.get("const")) for a in alts):
            return [f"{where}: oneOf is only accepted with numeric const alternatives"]
        return []
    t = field.get("type")
    if not isinstance(t, str):
        return [f"{where}: type must be one type name, got {json.dumps(t)}"]
    if t in _SCALARS:
        enc = field.get("contentEncoding")
        ok = enc is None or (t == "string" and enc == "base64")
        return [] if ok else [f"{where}: contentEncoding {json.dumps(enc)} is not supported"]
    if t == "object":
        return viewer_problems(field, where, embedded)
    if t == "array":
        items = field.get("items")
        if not isinstance(items, dict):
            return [f"{where}: an array needs one items schema"]
        it = items.get("type")
        if it == "array":
            return [f"{where}: arrays of arrays are not supported (flatten, or wrap in objects)"]
        if it == "object":
            return viewer_problems(items, f"{where}[]", embedded)
        if not isinstance(it, str) or it not in _SCALARS:
            return [f"{where}[]: item type must be one scalar or object type name, got {json.dumps(it)}"]
        if "contentEncoding" in items:
            return [f"{where}[]: contentEncoding on array items is not supported"]
        return _field_problems(items, f"{where}[]", embedded)
    return [f"{where}: type {json.dumps(t)} is not supported"]


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
