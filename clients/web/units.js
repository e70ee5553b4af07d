// The units of the quantities a record shows, as the ontology gives them: each quantity
// property's qudt:hasUnit and that unit's qudt:symbol (ontology/cassia.ttl), read once by one
// SPARQL query. A record's field is its property's local name in snake_case ("gripper_opening"
// is cassia:gripperOpening; ontology/crud.py), a vector field has the unit its three parts share.
import { api } from "./api.js";

const CASSIA = "http://cassia.dev/ont#";
const QUERY = `PREFIX qudt: <http://qudt.org/schema/qudt/>
SELECT ?property ?symbol WHERE { ?property qudt:hasUnit ?unit . ?unit qudt:symbol ?symbol }`;
const VECTORS = { base: ["x", "y", "z"], position: ["x", "y", "z"],
                  extent: ["extentX", "extentY", "extentZ"] };

let symbols = new Map(); // property local name -> its unit's symbol; none when unclear

// Read the units; without them (the query refused or failed) numbers show bare, as before.
export async function loadUnits() {
  let result;
  try {
    result = await api("sparql", { method: "POST", body: QUERY, headers: {
      "Content-Type": "application/sparql-query", Accept: "application/sparql-results+json" } });
  } catch (e) {
    console.warn("units not loaded:", e);
    return;
  }
  const seen = new Map();
  for (const b of result.results.bindings) {
    if (!b.property.value.startsWith(CASSIA)) continue;
    const name = b.property.value.slice(CASSIA.length);
    seen.set(name, (seen.get(name) || new Set()).add(b.symbol.value));
  }
  // A property given two units (a user's edit) has no clear one: it shows none.
  symbols = new Map([...seen].filter(([, s]) => s.size === 1).map(([n, s]) => [n, [...s][0]]));
}

const propertyOf = (field) => field.replace(/_([a-z])/g, (_, c) => c.toUpperCase());

// The symbol to show after a field's value, or null.
export function unitOf(field) {
  const parts = (VECTORS[field] || [propertyOf(field)]).map((p) => symbols.get(p));
  return parts[0] && parts.every((s) => s === parts[0]) ? parts[0] : null;
}

// A field's value as the details show it: "1.5 kg", "0.6, 0.2, 0.75 m".
export function withUnit(field, value) {
  const text = Array.isArray(value) ? value.join(", ") : String(value);
  const numbers = [value].flat().every((v) => typeof v === "number");
  const unit = numbers ? unitOf(field) : null;
  return unit ? `${text} ${unit}` : text;
}
