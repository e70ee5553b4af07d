"""Live environment state with history, and episodic memory of executed actions.

KnowRob's temporal scoping of facts: every change of a state variable is a timestamped
``cassia:StateEvent`` in the history graph, kept forever; the state graph holds the current
value of each variable, so "now" is one lookup and "at time t" replays the history
(O(E) in the number of events). State changes never trigger reasoning (they are not static
facts). Variables: an object's location (on / inside a surface), a door's state
(open/closed), a device's state (free text such as on/off), an actor's availability.
"""
from __future__ import annotations

import uuid
from collections.abc import Sequence
from datetime import datetime, timedelta, timezone

from rdflib import Literal, URIRef
from rdflib.namespace import RDF, XSD

from . import terms
from .errors import KnowledgeError
from .vocab import CASSIA, HISTORY_GRAPH, SOMA, SPARQL_PREFIXES, STATE_GRAPH

KINDS = ("location", "door", "device", "availability")
RELATIONS = {"on": SOMA.isOntopOf, "inside": SOMA.isInsideOf}
_PRED = {"door": CASSIA.doorState, "device": CASSIA.deviceState,
         "availability": CASSIA.isAvailable}
_DOOR_VALUES = ("open", "closed")
# How far ahead of this clock an event's time may be: the clocks of devices and clients drift
# a little. Further ahead it is refused: the state records what has happened, and a
# future-dated event would have become "now" at once.
FUTURE_SLACK = timedelta(seconds=60)


def _validate(kb, entity: str, kind: str, value, relation: str | None):
    """Return (subject, state triples to set) for one change, or raise KnowledgeError."""
    if kind not in KINDS:
        raise KnowledgeError(f"unknown state kind {kind!r}; use one of {KINDS}", term=kind)
    subject = terms.individual(entity, "entity")
    if not bool(kb.query("ASK { ?s a ?t }", init_bindings={"s": subject}).askAnswer):
        raise KnowledgeError(f"unknown object or actor {entity!r}", term=entity)
    if kind == "location":
        if relation is not None and relation not in RELATIONS:
            raise KnowledgeError(f"relation must be 'on' or 'inside', not {relation!r}",
                                 term="relation")
        place = terms.individual(value, "value") if isinstance(value, str) else None
        if place is None or not bool(kb.query("ASK { ?s a ?t }",
                                               init_bindings={"s": place}).askAnswer):
            raise KnowledgeError(f"unknown surface {value!r}", term=str(value))
        relation = relation or default_relation(kb, place)
        rel = RELATIONS[relation]
        _refuse_cycle(kb, subject, place, relation)
        return subject, [(subject, rel, place)], Literal(terms.local(place)), rel
    if kind == "availability":
        if not terms.is_instance(kb, subject, CASSIA.Actor):
            raise KnowledgeError(f"{entity!r} is not an actor", term=entity)
        if not isinstance(value, bool):
            raise KnowledgeError(f"availability must be true or false, not {value!r}",
                                 term="value")
        return subject, [(subject, _PRED[kind], Literal(value))], Literal(value), None
    if kind == "door":
        has_door = kb.query("ASK { ?s <%s> true }" % CASSIA.hasDoor,
                            init_bindings={"s": subject}).askAnswer
        if not has_door:
            raise KnowledgeError(f"{entity!r} has no door", term=entity)
        if value not in _DOOR_VALUES:
            raise KnowledgeError(f"door state must be 'open' or 'closed', not {value!r}",
                                 term="value")
    elif not terms.is_instance(kb, subject, CASSIA.Device):
        raise KnowledgeError(f"{entity!r} is not a device", term=entity)
    if not isinstance(value, str) or not value:
        raise KnowledgeError(f"{kind} state must be a non-empty string", term="value")
    return subject, [(subject, _PRED[kind], Literal(value))], Literal(value), None


def default_relation(kb, place: URIRef) -> str:
    """How an object put on ``place`` is there when nobody says: inside a container (the
    box, a cupboard, the fridge), on anything else (a shelf, the table)."""
    return "inside" if terms.is_instance(kb, place, CASSIA.Container) else "on"


def _refuse_cycle(kb, subject: URIRef, place: URIRef, relation: str) -> None:
    """KnowledgeError when ``subject`` would end up on or inside itself: ``place`` is the
    subject, or is now (through the current locations, followed to the top) on or inside it."""
    at, seen = place, set()
    while at not in seen:
        if at == subject:
            what = "itself" if place == subject else f"{terms.local(place)}, which is on or " \
                                                     f"inside {terms.local(subject)}"
            raise KnowledgeError(f"{terms.local(subject)} cannot be {relation} {what}",
                                 term="value")
        seen.add(at)
        rows = list(kb.query("SELECT ?p WHERE { ?s ?r ?p VALUES ?r { <%s> <%s> } }"
                             % tuple(RELATIONS.values()), init_bindings={"s": at},
                             default_graph_uris=[STATE_GRAPH]))
        if not rows:
            return
        at = rows[0][0]


def change_triples(kb, entity: str, kind: str, value, *, relation: str | None = None,
                   at: datetime | None = None, seq: int | None = None):
    """Validate one change; return ``(event_iri, history_triples, state_triples, removals)``.
    Used by :func:`record_event` and by the seed (to write many changes in one go)."""
    subject, state, lit, rel = _validate(kb, entity, kind, value, relation)
    when = terms.utc(at)
    now = datetime.now(timezone.utc)
    if when > now + FUTURE_SLACK:
        raise KnowledgeError(f"at {when.isoformat()} is in the future (now is "
                             f"{now.isoformat(timespec='seconds')}): the state records what "
                             "has happened", term="at")
    event = terms.individual(f"event_{uuid.uuid4().hex}")
    seq = _next_seq(kb) if seq is None else seq
    hist = [(event, RDF.type, CASSIA.StateEvent), (event, CASSIA.aboutEntity, subject),
            (event, CASSIA.stateKind, Literal(kind)), (event, CASSIA.stateValue, lit),
            (event, CASSIA.eventTime, terms.dt_literal(when)),
            (event, CASSIA.sequence, Literal(seq, datatype=XSD.integer))]
    if rel is not None:
        hist.append((event, CASSIA.stateRelation, rel))
    latest = _latest_time(kb, subject, kind)
    if latest is not None and latest > when:
        state, removals = [], []  # a back-dated event changes history, not the present
    elif kind == "location":
        removals = [(subject, r, None) for r in RELATIONS.values()]
    else:
        removals = [(subject, _PRED[kind], None)]
    return event, hist, state, removals


def record_event(kb, entity: str, kind: str, value, *, relation: str | None = None,
                 at: datetime | None = None) -> str:
    """Record one state change at ``at`` (default now); returns the event IRI. An unknown
    entity/surface, kind or value raises KnowledgeError and records nothing."""
    with kb._write():  # one transaction for the event and the current-state update
        event, hist, state, removals = change_triples(kb, entity, kind, value,
                                                      relation=relation, at=at)
        kb.add_triples(hist, graph=HISTORY_GRAPH)
        kb.add_triples(state, graph=STATE_GRAPH, remove=removals)
    return str(event)


def _next_seq(kb) -> int:
    rows = list(kb.query("SELECT (MAX(?n) AS ?m) WHERE { ?e <%s> ?n }" % CASSIA.sequence,
                         default_graph_uris=[HISTORY_GRAPH]))
    m = rows[0][0] if rows else None
    return int(m) + 1 if m is not None else 1


def _latest_time(kb, subject: URIRef, kind: str) -> datetime | None:
    rows = kb.query("SELECT ?t WHERE { ?e <%s> ?s ; <%s> ?k ; <%s> ?t }"
                    % (CASSIA.aboutEntity, CASSIA.stateKind, CASSIA.eventTime),
                    default_graph_uris=[HISTORY_GRAPH],
                    init_bindings={"s": subject, "k": Literal(kind)})
    times = [terms.parse_dt(r[0]) for r in rows]
    return max(times) if times else None


def history(kb, entity: str | None = None, kind: str | None = None) -> list[dict]:
    """Every recorded event (optionally of one entity and/or kind), oldest first."""
    bindings = {}
    if entity is not None:
        bindings["s"] = terms.individual(entity, "entity")
    if kind is not None:
        if kind not in KINDS:
            raise KnowledgeError(f"unknown state kind {kind!r}", term=kind)
        bindings["k"] = Literal(kind)
    rows = kb.query(SPARQL_PREFIXES + """
        SELECT ?e ?s ?k ?v ?t ?n ?r WHERE {
          ?e a cassia:StateEvent ; cassia:aboutEntity ?s ; cassia:stateKind ?k ;
             cassia:stateValue ?v ; cassia:eventTime ?t ; cassia:sequence ?n .
          OPTIONAL { ?e cassia:stateRelation ?r } }""",
                    default_graph_uris=[HISTORY_GRAPH], init_bindings=bindings)
    events = []
    for e, s, k, v, t, n, r in rows:
        ev = {"event": str(e), "entity": terms.local(s), "kind": str(k),
              "value": v.toPython() if str(k) == "availability" else str(v),
              "time": terms.parse_dt(t), "seq": int(n)}
        if r is not None:
            ev["relation"] = "on" if r == SOMA.isOntopOf else "inside"
        events.append(ev)
    return sorted(events, key=lambda ev: (ev["time"], ev["seq"]))


def state(kb, at: datetime | None = None) -> dict:
    """The environment state now (``at`` None) or at time ``at``:
    ``{"time", "objects": {id: {"relation", "surface"}}, "doors": {id: str},
    "devices": {id: str}, "actors": {id: bool}}``."""
    out: dict = {"time": terms.utc(at), "objects": {}, "doors": {}, "devices": {},
                 "actors": {}}
    if at is None:
        events = [{"entity": terms.local(s), "kind": _kind_of(p), "value": o,
                   "relation": "on" if p == SOMA.isOntopOf else "inside"}
                  for s, p, o in kb.query("SELECT ?s ?p ?o WHERE { ?s ?p ?o }",
                                          default_graph_uris=[STATE_GRAPH])
                  if _kind_of(p) is not None]
    else:
        when = terms.utc(at)
        events = [e for e in history(kb) if e["time"] <= when]
    for ev in events:  # later events overwrite earlier ones
        value = ev["value"]
        if ev["kind"] == "location":
            out["objects"][ev["entity"]] = {"relation": ev.get("relation", "on"),
                                            "surface": terms.local(value)}
        elif ev["kind"] == "door":
            out["doors"][ev["entity"]] = str(value)
        elif ev["kind"] == "device":
            out["devices"][ev["entity"]] = str(value)
        else:
            out["actors"][ev["entity"]] = value.toPython() if isinstance(value, Literal) \
                else bool(value)
    return out


def _kind_of(pred) -> str | None:
    if pred in RELATIONS.values():
        return "location"
    for kind, p in _PRED.items():
        if p == pred:
            return kind
    return None


# ---- episodic memory ----
_OUTCOMES = ("succeeded", "failed", "aborted")


def record_action(kb, task: str, performer: str | Sequence[str], start: datetime,
                  end: datetime, outcome: str = "succeeded", ident: str | None = None) -> str:
    """Keep one executed task as an action (KnowRob episodic memory); returns its IRI.
    ``task`` is a task id such as ``unpack_groceries.task_4``; ``performer`` an actor, or
    the actors that shared it (a handover: each is ``performedBy``); ``ident`` the action's
    local name (default a new one): a caller that names it can later look it up by that
    name."""
    task_iri = terms.require_instance(kb, task, CASSIA.Task, "task")
    names = [performer] if isinstance(performer, str) else list(dict.fromkeys(performer))
    if not names:
        raise KnowledgeError("performer: at least one actor", term="performer")
    actors = [terms.require_instance(kb, n, CASSIA.Actor, "performer") for n in names]
    t0, t1 = terms.utc(start, "start"), terms.utc(end, "end")
    if t1 < t0:
        raise KnowledgeError("end is before start", term="end")
    if outcome not in _OUTCOMES:
        raise KnowledgeError(f"outcome must be one of {_OUTCOMES}, not {outcome!r}",
                             term="outcome")
    action = terms.individual(ident or f"action_{uuid.uuid4().hex}", "action")
    kb.add_triples([(action, RDF.type, CASSIA.ExecutedAction),
                    (action, CASSIA.executesTask, task_iri),
                    *((action, CASSIA.performedBy, actor) for actor in actors),
                    (action, CASSIA.startTime, terms.dt_literal(t0)),
                    (action, CASSIA.endTime, terms.dt_literal(t1)),
                    (action, CASSIA.outcome, Literal(outcome))], graph=HISTORY_GRAPH)
    return str(action)


def actions(kb, task: str | None = None, performer: str | None = None) -> list[dict]:
    """Executed actions, oldest first: dicts with action, task, performers (sorted: a shared
    task has several), performer (them joined by "+"), start, end, outcome; ``performer``
    selects the actions that actor took part in."""
    bindings = {}
    if task is not None:
        bindings["t"] = terms.individual(task, "task")
    rows = kb.query(SPARQL_PREFIXES + """
        SELECT ?x ?t ?a ?s ?e ?o WHERE {
          ?x a cassia:ExecutedAction ; cassia:executesTask ?t ; cassia:performedBy ?a ;
             cassia:startTime ?s ; cassia:endTime ?e ; cassia:outcome ?o }""",
                    default_graph_uris=[HISTORY_GRAPH], init_bindings=bindings)
    found: dict[str, dict] = {}
    for x, t, a, s, e, o in rows:
        d = found.setdefault(str(x), {"action": str(x), "task": terms.local(t),
                                      "performers": [], "start": terms.parse_dt(s),
                                      "end": terms.parse_dt(e), "outcome": str(o)})
        d["performers"].append(terms.local(a))
    out = []
    for d in found.values():
        d["performers"] = sorted(set(d["performers"]))
        d["performer"] = "+".join(d["performers"])
        if performer is None or performer in d["performers"]:
            out.append(d)
    return sorted(out, key=lambda d: (d["start"], d["action"]))
