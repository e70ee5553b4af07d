"""The units of the quantities a record shows, as the service's ontology gives them: each
quantity property's ``qudt:hasUnit`` and that unit's ``qudt:symbol`` (ontology/cassia.ttl),
read by one SPARQL query. The web page does the same (clients/web/units.js).

A record's field is its property's local name in snake_case (``gripper_opening`` is
``cassia:gripperOpening``, as ontology/crud.py maps them); a vector field (a base pose, a
position, an extent) has the unit its three parts share, else none.
"""
from __future__ import annotations

import re
import sys
from typing import Any

from clients.client import CassiaClient, CassiaError

CASSIA = "http://cassia.dev/ont#"
QUERY = """PREFIX qudt: <http://qudt.org/schema/qudt/>
SELECT ?property ?symbol WHERE { ?property qudt:hasUnit ?unit . ?unit qudt:symbol ?symbol }"""
VECTORS = {"base": ("x", "y", "z"), "position": ("x", "y", "z"),
           "extent": ("extentX", "extentY", "extentZ")}


def load_units(client: CassiaClient) -> dict[str, str]:
    """Property local name -> its unit's symbol; a property given two units (a user's edit)
    has no clear one and is left out."""
    seen: dict[str, set[str]] = {}
    for row in client.sparql(QUERY).rows:
        prop, symbol = str(row.get("property", "")), row.get("symbol")
        if prop.startswith(CASSIA) and isinstance(symbol, str):
            seen.setdefault(prop[len(CASSIA):], set()).add(symbol)
    return {name: next(iter(s)) for name, s in seen.items() if len(s) == 1}


def unit_of(units: dict[str, str], field: str) -> str | None:
    parts = {units.get(p) for p in VECTORS.get(field, (_property_of(field),))}
    return parts.pop() if len(parts) == 1 else None


def with_unit(units: dict[str, str], field: str, value: Any) -> str:
    """A field's value as people read it: ``1.5 kg``, ``0.6, 0.2, 0.75 m``, ``yes``."""
    values = value if isinstance(value, (list, tuple)) else [value]
    text = ", ".join("yes" if v is True else "no" if v is False else str(v) for v in values)
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    unit = unit_of(units, field) if numbers else None
    return f"{text} {unit}" if unit else text


def facts_with_units(client: CassiaClient, record: dict[str, Any], prog: str
                     ) -> list[tuple[str, str]]:
    """A record's ``(field, value)`` rows for people, each quantity with its unit; if the
    units cannot be read, the numbers bare and one line on stderr saying why."""
    try:
        units = load_units(client)
    except CassiaError as error:
        print(f"{prog}: units not shown: {error}", file=sys.stderr)
        units = {}
    return [(k, with_unit(units, k, v)) for k, v in record.items()
            if v is not None and v != [] and k != "id"]


def _property_of(field: str) -> str:
    return re.sub(r"_([a-z])", lambda m: m.group(1).upper(), field)
