"""Config values given on Snakemake's command line, typed as the schema asks.

Snakemake reads `--config view='{forward: 90}'` with YAML's base loader, so every scalar
inside a nested value arrives as a string ("90"), and the schema then refuses it.
`coerce(config, schema)` walks the config beside the schema (properties,
additionalProperties, items, oneOf/anyOf, local $refs) and turns a string into the
number, integer, boolean or null the schema allows there, when the schema does not also
allow a string there and the string reads as one. Anything else is left for the schema's
validation to name. Nothing here prints or exits.
"""
from __future__ import annotations

import math
from typing import Any

NULLS = {"null", "~", "None", "none", ""}
TRUE = {"true", "True", "TRUE", "yes", "on"}
FALSE = {"false", "False", "FALSE", "no", "off"}


def _resolve(schema: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    ref = schema.get("$ref")
    if isinstance(ref, str) and ref.startswith("#/"):
        node: Any = root
        for part in ref[2:].split("/"):
            node = node.get(part, {}) if isinstance(node, dict) else {}
        return {**node, **{k: v for k, v in schema.items() if k != "$ref"}}
    return schema


def _branches(schema: dict[str, Any], root: dict[str, Any]) -> list[dict[str, Any]]:
    """The schema and its oneOf/anyOf alternatives, each resolved."""
    s = _resolve(schema, root)
    alts = [_resolve(a, root) for k in ("oneOf", "anyOf") for a in s.get(k, [])]
    return [s, *alts]


def _types(branches: list[dict[str, Any]]) -> set[str]:
    out: set[str] = set()
    for b in branches:
        t = b.get("type")
        out.update([t] if isinstance(t, str) else t or [])
        if "enum" in b:
            out.update({"string"} if any(isinstance(e, str) for e in b["enum"]) else set())
    return out


def _scalar(text: str, types: set[str]) -> Any:
    """The string as the first type it reads as, of those allowed; itself otherwise."""
    s = text.strip()
    if "integer" in types:
        try:
            return int(s)
        except ValueError:
            pass
    if "number" in types:
        try:
            v = float(s)
            if math.isfinite(v):
                return int(v) if s.lstrip("+-").isdigit() else v
        except ValueError:
            pass
    if "boolean" in types and (s in TRUE or s in FALSE):
        return s in TRUE
    if "null" in types and s in NULLS:
        return None
    return text


def coerce(value: Any, schema: dict[str, Any], root: dict[str, Any] | None = None) -> Any:
    """`value` with its strings typed where the schema wants another type (see above)."""
    root = schema if root is None else root
    branches = _branches(schema, root)
    types = _types(branches)
    if isinstance(value, str):
        return value if "string" in types or not types else _scalar(value, types)
    if isinstance(value, dict):
        obj = next((b for b in branches if "properties" in b or b.get("type") == "object"
                    or "additionalProperties" in b), None)
        if obj is None:
            return value
        props = obj.get("properties", {})
        extra = obj.get("additionalProperties")
        out = {}
        for k, v in value.items():
            sub = props.get(k, extra if isinstance(extra, dict) else None)
            out[k] = coerce(v, sub, root) if isinstance(sub, dict) else v
        return out
    if isinstance(value, list):
        arr = next((b for b in branches if "items" in b), None)
        if arr is None or not isinstance(arr["items"], dict):
            return value
        return [coerce(v, arr["items"], root) for v in value]
    return value
