"""Generic create/read/update/delete of the static facts, as plain dicts (for the REST layer).

Kinds and their fields are declared in :data:`KINDS`; every field maps to one predicate and one
value type. A record is validated whole before anything is written (unknown field, class,
capability or referenced individual, wrong datatype -> :class:`KnowledgeError` naming the
term), then written in one transaction. Capabilities are classes (TBox, ontology graph); all
other kinds are individuals in the instances graph. Recipes carry their tasks, whose
precedence is stored as ``hasNextStep`` (implies ``directlyPrecedes``, ``precedes``).
"""
from __future__ import annotations

from collections.abc import Mapping

from rdflib import Literal, URIRef
from rdflib.namespace import OWL, RDF, RDFS, XSD

from . import terms
from .errors import KnowledgeError
from .vocab import (CASSIA, INFERRED_GRAPH, INSTANCES_GRAPH, ONTOLOGY_GRAPH, SPARQL_PREFIXES,
                    STATE_GRAPH)

# field -> (predicate, value type). Types: str, float, int, bool, cap (capability class),
# ref:<Root> (an individual of that class), list:<type>, vec3:<p1,p2,p3>.
_ROBOT_FIELDS = {
    "label": (RDFS.label, "str"),
    "capabilities": (CASSIA.hasCapability, "list:cap"),
    "reaches": (CASSIA.canReach, "list:ref:Place"),
    "payload": (CASSIA.payload, "float"), "gripper_opening": (CASSIA.gripperOpening, "float"),
    "reach": (CASSIA.reach, "float"), "max_speed": (CASSIA.maxSpeed, "float"),
    "max_wrist_torque": (CASSIA.maxWristTorque, "float"),
    "base": (None, "vec3:x,y,z"), "has_door": (CASSIA.hasDoor, "bool"),
    "location": (CASSIA.hasLocation, "ref:Place"),
}
KINDS: dict[str, dict] = {
    "actor": {"root": CASSIA.Actor, "fields": _ROBOT_FIELDS},
    "device": {"root": CASSIA.Device, "fields": _ROBOT_FIELDS},
    "object": {"root": CASSIA.Item, "fields": {
        "label": (RDFS.label, "str"), "mass": (CASSIA.mass, "float"),
        "width": (CASSIA.width, "float"), "depth": (CASSIA.depth, "float"),
        "height": (CASSIA.height, "float")}},
    "surface": {"root": CASSIA.Place, "fields": {
        "label": (RDFS.label, "str"), "position": (None, "vec3:x,y,z"),
        "extent": (None, "vec3:extentX,extentY,extentZ"), "part_of": (CASSIA.partOf, "ref:Thing")}},
    "skill": {"root": CASSIA.Skill, "fields": {
        "label": (RDFS.label, "str"), "capability": (CASSIA.requiresCapability, "cap"),
        "performer": (CASSIA.performedBy, "ref:Actor")}},
    "recipe": {"root": CASSIA.Recipe, "fields": {
        "label": (RDFS.label, "str"), "realizes": (CASSIA.realizes, "ref:Service"),
        "tasks": (CASSIA.hasStep, "tasks")}},
    "service": {"root": CASSIA.Service, "fields": {"label": (RDFS.label, "str")}},
    "environment": {"root": CASSIA.Environment, "fields": {
        "label": (RDFS.label, "str"), "members": (CASSIA.hasMember, "list:ref:Actor")}},
    "capability": {"root": CASSIA.Capability, "fields": {
        "label": (RDFS.label, "str"), "parents": (RDFS.subClassOf, "list:cap")}},
}
TASK_FIELDS = {
    "capability": (CASSIA.requiresCapability, "cap"), "action": (CASSIA.actionType, "str"),
    "object": (CASSIA.actsOn, "ref:Item"), "surface": (CASSIA.targetSurface, "ref:Thing"),
    "location": (CASSIA.atLocation, "ref:Place"), "duration": (CASSIA.duration, "float"),
    "type": (CASSIA.typeCode, "int"), "index": (CASSIA.taskIndex, "str"),
    "predecessors": (None, "preds"),
}
_THING = OWL.Thing
_CAPABILITY_ROOTS = (CASSIA.Information, CASSIA.Operation)


def _kind(kind: str) -> dict:
    if kind not in KINDS:
        raise KnowledgeError(f"unknown kind {kind!r}; use one of {', '.join(KINDS)}", term=kind)
    return KINDS[kind]


def _root(name: str) -> URIRef | None:
    return None if name == "Thing" else CASSIA[name]


def _value(kb, vtype: str, value, field: str, pending: set) -> list:
    """Validate one field value; return the RDF objects it stands for."""
    if vtype.startswith("list:"):
        if not isinstance(value, (list, tuple)):
            raise KnowledgeError(f"{field} must be a list", term=field)
        return [o for v in value for o in _value(kb, vtype[5:], v, field, pending)]
    if vtype == "str":
        if not isinstance(value, str):
            raise KnowledgeError(f"{field} must be a string, not {value!r}", term=field)
        return [Literal(value)]
    if vtype in ("float", "int"):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                (vtype == "int" and not isinstance(value, int)):
            raise KnowledgeError(f"{field} must be a number ({vtype}), not {value!r}", term=field)
        return [Literal(float(value), datatype=XSD.double) if vtype == "float"
                else Literal(value, datatype=XSD.integer)]
    if vtype == "bool":
        if not isinstance(value, bool):
            raise KnowledgeError(f"{field} must be true or false, not {value!r}", term=field)
        return [Literal(value)]
    if vtype == "cap":
        return [terms.require_capability(kb, value, field)]
    if vtype.startswith("ref:"):
        iri = terms.individual(value, field)
        root = _root(vtype[4:])
        if iri in pending:
            return [iri]
        known = terms.is_instance(kb, iri, root) if root is not None else bool(
            kb.query("ASK { ?i a ?t }", init_bindings={"i": iri}).askAnswer)
        if not known:
            raise KnowledgeError(f"{field}: unknown {vtype[4:]} {value!r}", term=str(value))
        return [iri]
    raise AssertionError(vtype)


def build(kb, kind: str, data: Mapping, pending: set = frozenset()) -> tuple[URIRef, list]:
    """Validate a record and return ``(iri, triples)`` without writing anything.
    ``pending`` holds IRIs created in the same batch (seed), which count as known."""
    spec = _kind(kind)
    if not isinstance(data, Mapping):
        raise KnowledgeError(f"a {kind} must be a mapping", term=kind)
    ident = data.get("id")
    fields = spec["fields"]
    for key in data:
        if key not in fields and key not in ("id", "type"):
            raise KnowledgeError(f"unknown {kind} field {key!r}; known: "
                                 f"{', '.join(['id', 'type', *fields])}", term=key)
    if kind == "capability":
        subject = terms.cls(terms.check_id(ident), "id")
        triples = [(subject, RDF.type, OWL.Class)]
        parents = data.get("parents") or []
        if not parents:
            raise KnowledgeError("a capability needs parents (e.g. ['Operation'])",
                                 term="parents")
        named = {p: terms.cls(p, "parents") for p in parents if isinstance(p, str)} \
            if isinstance(parents, (list, tuple)) else {}
        for parent, klass in named.items():
            if terms.is_subclass(kb, klass, subject):
                raise KnowledgeError(f"parents: {parent!r} is {ident!r} or one of its "
                                     "subcapabilities; the hierarchy cannot have a cycle",
                                     term="parents")
        # The hierarchy has two roots (paper section 3): a capability is about information
        # or about operating on the world, not both.
        kinds = {terms.local(root): p for p, klass in named.items() for root in _CAPABILITY_ROOTS
                 if terms.is_subclass(kb, klass, root)}
        if len(kinds) > 1:
            raise KnowledgeError(f"parents: {kinds['Information']!r} is an Information and "
                                 f"{kinds['Operation']!r} an Operation capability; a "
                                 "capability is under one of the two roots", term="parents")
    else:
        subject = terms.individual(terms.check_id(ident))
        klass = terms.cls(data.get("type") or terms.local(spec["root"]))
        if not terms.is_subclass(kb, klass, spec["root"]):
            raise KnowledgeError(f"type: {data.get('type')!r} is not a kind of "
                                 f"{terms.local(spec['root'])}", term=str(data.get("type")))
        triples = [(subject, RDF.type, klass), (subject, RDF.type, OWL.NamedIndividual)]
    mine = set(pending) | {subject}
    for key, value in data.items():
        if key in ("id", "type") or value is None:
            continue
        pred, vtype = fields[key]
        if vtype.startswith("vec3:"):
            if not (isinstance(value, (list, tuple)) and len(value) == 3):
                raise KnowledgeError(f"{key} must be a list of 3 numbers", term=key)
            for name, v in zip(vtype[5:].split(","), value):
                triples += [(subject, CASSIA[name], o) for o in _value(kb, "float", v, key, mine)]
        elif vtype == "tasks":
            triples += _tasks(kb, subject, value, mine)
        else:
            triples += [(subject, pred, o) for o in _value(kb, vtype, value, key, mine)]
    return subject, triples


def _tasks(kb, recipe: URIRef, tasks, pending: set) -> list:
    if not isinstance(tasks, (list, tuple)):
        raise KnowledgeError("tasks must be a list", term="tasks")
    ids = {}
    for t in tasks:
        if not isinstance(t, Mapping) or "id" not in t:
            raise KnowledgeError("every task needs an id", term="tasks")
        ids[str(t["id"])] = terms.individual(f"{terms.local(recipe)}.task_{t['id']}", "tasks.id")
    triples = []
    for t in tasks:
        task = ids[str(t["id"])]
        for key in t:
            if key != "id" and key not in TASK_FIELDS:
                raise KnowledgeError(f"unknown task field {key!r}", term=key)
        if "capability" not in t:
            raise KnowledgeError(f"task {t['id']} needs a capability", term="capability")
        klass = CASSIA.TransportTask if t["capability"] == "Transport" else (
            CASSIA.PickAndPlaceTask if t["capability"] == "PickAndPlace" else CASSIA.Task)
        triples += [(recipe, CASSIA.hasStep, task), (task, RDF.type, klass),
                    (task, RDF.type, OWL.NamedIndividual),
                    (task, CASSIA.taskIndex, Literal(str(t["id"])))]
        for key, value in t.items():
            if key in ("id", "index") or value is None:
                continue
            pred, vtype = TASK_FIELDS[key]
            if vtype == "preds":
                for p in value:
                    if str(p) not in ids:
                        raise KnowledgeError(f"task {t['id']}: unknown predecessor {p!r}",
                                             term=str(p))
                    triples.append((ids[str(p)], CASSIA.hasNextStep, task))
            else:
                triples += [(task, pred, o) for o in _value(kb, vtype, value, key, pending)]
    return triples


def _graph(kind: str) -> str:
    return ONTOLOGY_GRAPH if kind == "capability" else INSTANCES_GRAPH


def _subject(kind: str, ident: str) -> URIRef:
    return terms.cls(ident, "id") if kind == "capability" else terms.individual(ident)


def exists(kb, kind: str, ident: str) -> bool:
    spec = _kind(kind)
    if kind == "capability":
        return terms.is_subclass(kb, _subject(kind, ident), spec["root"])
    return terms.is_instance(kb, _subject(kind, ident), spec["root"])


def name_taken(kb, kind: str, ident: str) -> bool:
    """Whether a record of ``kind`` named ``ident`` would clash with a term the knowledge
    base already describes, of any kind: a device named like an actor or an object would
    otherwise merge into it (one individual with both types)."""
    return kb.query("ASK { ?s ?p ?o }", init_bindings={"s": _subject(kind, ident)}).askAnswer


def create(kb, kind: str, data: Mapping) -> dict:
    """Create one record; an existing id (of any kind) raises KnowledgeError. Returns
    :func:`get`'s dict."""
    # Checks, build and write in one write transaction (under the write locks): two
    # concurrent creates of one id must not both pass the checks and merge into one record.
    with kb._write():  # the read-back fails if the record is broken: then nothing is written
        if exists(kb, kind, data.get("id") if isinstance(data, Mapping) else None):
            raise KnowledgeError(f"{kind} {data['id']!r} already exists", term=str(data["id"]))
        if name_taken(kb, kind, data["id"]):
            raise KnowledgeError(f"id {data['id']!r} is already the name of something else",
                                 term="id")
        _, triples = build(kb, kind, data)
        kb.add_triples(triples, graph=_graph(kind))
        record = get(kb, kind, data["id"])
    return record


def update(kb, kind: str, ident: str, changes: Mapping) -> dict:
    """Replace the given fields of a record (others kept), in one transaction."""
    # Read, merge and write in one write transaction (under the write locks): reading the
    # record before taking them let a concurrent update of another field (another thread or
    # process) be overwritten with the stale value read here, a write acknowledged and lost.
    with kb._write():  # the read-back fails if the record broke: then nothing is written
        current = get(kb, kind, ident)
        merged = {**current, **dict(changes), "id": ident}
        _, triples = build(kb, kind, merged)
        removals = _removals(kb, kind, ident)
        if kind == "capability":
            # A capability is a class of the ontology, more than its fields: only the fields
            # sent are rewritten, so its rdfs:comment, its equivalences and an unchanged label
            # (with its language tag) stay as the ontology file has them.
            preds = {pred for key, (pred, _) in _kind(kind)["fields"].items() if key in changes}
            removals = [(_subject(kind, ident), pred, None) for pred in preds]
            triples = [t for t in triples if t[1] in preds]
        kb.add_triples(triples, graph=_graph(kind), remove=removals)
        record = get(kb, kind, ident)
    return record


def delete(kb, kind: str, ident: str) -> None:
    """Delete a record, its recipe tasks and every triple that refers to it."""
    with kb._write():  # what to remove is read under the write locks, like update's
        get(kb, kind, ident)
        removals = _removals(kb, kind, ident, refs=True)
        kb.add_triples([], graph=_graph(kind), remove=removals)
        # What the reasoner inferred about the record goes with it: its inferred types would
        # otherwise keep it "existing" until the next run for the reads that do not wait for
        # one (a create of the same id right after the delete was refused as a duplicate).
        kb.add_triples([], graph=INFERRED_GRAPH, remove=removals)
        # Its current state (location, door, availability) goes too; its history stays.
        kb.add_triples([], graph=STATE_GRAPH, remove=[(_subject(kind, ident), None, None)])


def users(kb, kind: str, ident: str, limit: int = 5) -> list[str]:
    """What an asserted triple ties to a capability: its subclasses, the actors that have it,
    the tasks and skills that require it (local names, at most ``limit``). Deleting a
    capability in use would orphan them: the offers could no longer be computed. Other kinds
    have no users: deleting one removes every reference to it."""
    if kind != "capability":
        return []
    subject = _subject(kind, ident)
    rows = kb.query("SELECT DISTINCT ?x WHERE { GRAPH ?g { ?x ?p ?c } FILTER(?x != ?c) } "
                    f"LIMIT {int(limit)}", named_graph_uris=[ONTOLOGY_GRAPH, INSTANCES_GRAPH],
                    init_bindings={"c": subject})
    return sorted(terms.local(r[0]) if isinstance(r[0], URIRef) else str(r[0]) for r in rows)


def _removals(kb, kind: str, ident: str, refs: bool = False) -> list:
    subject = _subject(kind, ident)
    out = [(subject, None, None)]
    if kind == "recipe":
        for row in kb.query("SELECT ?t WHERE { ?r <%s> ?t }" % CASSIA.hasStep,
                            init_bindings={"r": subject}):
            out += [(row[0], None, None), (None, None, row[0])]
    if refs:
        out.append((None, None, subject))
    return out


def get(kb, kind: str, ident: str) -> dict:
    """One record as a dict (``id``, ``type`` and every set field)."""
    spec = _kind(kind)
    if not exists(kb, kind, ident):
        raise KnowledgeError(f"unknown {kind} {ident!r}", term=str(ident))
    subject = _subject(kind, ident)
    rows = kb.query("SELECT ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }",
                    named_graph_uris=[_graph(kind)], init_bindings={"s": subject})
    by_pred: dict = {}
    for p, o in rows:
        by_pred.setdefault(p, []).append(o)
    out: dict = {"id": ident}
    if kind != "capability":
        types = [t for t in by_pred.get(RDF.type, []) if t != OWL.NamedIndividual]
        out["type"] = terms.local(types[0]) if types else None
    for key, (pred, vtype) in spec["fields"].items():
        if vtype.startswith("vec3:"):
            vals = [by_pred.get(CASSIA[n], [None])[0] for n in vtype[5:].split(",")]
            if all(v is not None for v in vals):
                out[key] = [float(v) for v in vals]
        elif vtype == "tasks":
            out[key] = _get_tasks(kb, by_pred.get(pred, []))
        elif pred in by_pred:
            vals = [_py(o, vtype) for o in by_pred[pred]]
            out[key] = sorted(vals) if vtype.startswith("list:") else vals[0]
    return out


def _py(o, vtype: str):
    if isinstance(o, Literal):
        return o.toPython() if vtype not in ("str",) else str(o)
    return terms.local(o)


def _get_tasks(kb, tasks) -> list[dict]:
    out = []
    for task in tasks:
        rows = kb.query("SELECT ?p ?o WHERE { ?t ?p ?o }", init_bindings={"t": task})
        by_pred: dict = {}
        for p, o in rows:
            by_pred.setdefault(p, []).append(o)
        d = {"id": str(by_pred[CASSIA.taskIndex][0])}
        for key, (pred, vtype) in TASK_FIELDS.items():
            if pred is not None and pred in by_pred and key != "index":
                d[key] = _py(by_pred[pred][0], vtype)
        preds = kb.query("SELECT ?i WHERE { ?p <%s> ?t . ?p <%s> ?i }"
                         % (CASSIA.hasNextStep, CASSIA.taskIndex), init_bindings={"t": task})
        d["predecessors"] = sorted(str(r[0]) for r in preds)
        out.append(d)
    return sorted(out, key=lambda d: (len(d["id"]), d["id"]))


def list_(kb, kind: str) -> list[dict]:
    """Every record of a kind, sorted by id."""
    spec = _kind(kind)
    if kind == "capability":
        q = SPARQL_PREFIXES + ("SELECT DISTINCT ?x WHERE { GRAPH <%s> { ?x rdfs:subClassOf+ "
                               "?root } FILTER(STRSTARTS(STR(?x), STR(cassia:))) }"
                               % ONTOLOGY_GRAPH)
    else:
        q = SPARQL_PREFIXES + ("SELECT DISTINCT ?x WHERE { GRAPH <%s> { ?x rdf:type ?k } "
                               "?k rdfs:subClassOf* ?root }" % INSTANCES_GRAPH)
    ids = sorted({terms.local(r[0]) for r in kb.query(q, init_bindings={"root": spec["root"]})
                  if isinstance(r[0], URIRef)})
    return [get(kb, kind, i) for i in ids]


__all__ = ["KINDS", "build", "create", "get", "update", "delete", "list_", "exists",
           "users"]
