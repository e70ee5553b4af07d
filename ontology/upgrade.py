"""Bring a store's ontology graph up to the ontology file's version: a three-way merge.

The ontology file is loaded into a store once (:mod:`ontology.setup`), so a data directory
made with an older file kept that file's axioms and documentation for ever. Each version of
the file (its ``owl:versionIRI``) is a set-up step of its own. The store keeps the file's text
as it last took it (the *base*, in a table of its SQLite file); on open, a store whose step
for this version is not done gets, in one transaction, the file's changes since the base:
triples the new file has and the base had not are added, triples the base had and the new
file has not are removed where the store still has them. What the store's user changed is
theirs: a triple they removed is not brought back unless the file newly states it, one they
added stays, and a label or comment they gave a term is not joined by the file's new one.

A store older than the base table takes as base the shipped copy of the file of its version
(``versions/cassia-<versionInfo>.ttl``); without one (before 1.0) it only gets the
``rdfs:label`` / ``rdfs:comment`` of the terms that have none of that kind, and the version
header. A graph the user emptied or replaced (no Cassia ontology header) is left as it is.
The file has no blank nodes, so triples compare as they are.

Cost: one parse of the file (and of the base) and set differences, once per version.
"""
from __future__ import annotations

import sqlite3
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import rdflib
from rdflib.namespace import OWL, RDF, RDFS

from . import setup
from .vocab import ONTOLOGY_GRAPH

if TYPE_CHECKING:
    from .kb import KnowledgeBase

ANNOTATIONS = (RDFS.label, RDFS.comment)
_HEADER = (OWL.versionIRI, OWL.versionInfo)
BASE_TABLE = "cassia_ontology_base"  # one row: the file's version and text, as last taken
VERSIONS_DIR = Path(__file__).with_name("versions")  # released files, for older stores


@lru_cache(maxsize=4)
def file_version(path: Path) -> tuple[rdflib.Graph, str | None]:
    """The parsed ontology file and its ``owl:versionIRI`` (None when it has none); parsed
    once per process (do not change the graph)."""
    g = rdflib.Graph()
    g.parse(path, format="turtle")
    version = next(g.objects(None, OWL.versionIRI), None)
    return g, str(version) if version is not None else None


def step_name(version: str) -> str:
    return f"ontology {version}"


def missing_documentation(stored: rdflib.Graph, source: rdflib.Graph) -> tuple[list, list]:
    """``(add, remove)``: the annotations of ``source`` for terms that ``stored`` has without
    an annotation of that kind, and the new version header in place of the stored one.
    Empty when ``stored`` does not have the file's ontology (a graph the user emptied or
    replaced)."""
    ontology = next(source.subjects(RDF.type, OWL.Ontology), None)
    if ontology is None or (ontology, RDF.type, OWL.Ontology) not in stored:
        return [], []
    add = [(s, p, o) for p in ANNOTATIONS for s, o in source.subject_objects(p)
           if (s, None, None) in stored and stored.value(s, p) is None]
    header = [(ontology, p, o) for p in _HEADER for o in source.objects(ontology, p)]
    if all(t in stored for t in header):
        return add, []
    return add + header, [(ontology, p, None) for p in _HEADER]


def merge(stored: rdflib.Graph, base: rdflib.Graph, source: rdflib.Graph) -> tuple[list, list]:
    """``(add, remove)``: ``source``'s changes since ``base``, as far as ``stored`` (the
    user's graph, loaded from ``base``) has not changed the same things (module docstring)."""
    new, old = set(source), set(base)
    remove = [t for t in old - new if t in stored]
    add = []
    for s, p, o in new - old:
        if (s, p, o) in stored:
            continue
        if p in ANNOTATIONS and set(stored.objects(s, p)) - set(base.objects(s, p)):
            continue  # the user's own label or comment stays the only one
        add.append((s, p, o))
    return add, remove


def mark_loaded(db: sqlite3.Connection, path: Path) -> None:
    """Inside the write that loaded the file ``path``: its version needs no upgrade, and its
    text is the base of the next one."""
    version = file_version(path)[1]
    if version is not None:
        setup.mark(db, step_name(version))
    _save_base(db, path, version)


def document(kb: KnowledgeBase, path: Path) -> None:
    """Bring ``kb``'s ontology graph up to the file ``path``'s version, once per version (see
    the module's docstring)."""
    source, version = file_version(path)
    step = step_name(version) if version is not None else None
    if step is None or step in setup.done(kb._db):
        return
    with kb.transaction():
        if step in setup.done(kb._db):  # another process was first
            return
        stored = kb.query("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH <%s> { ?s ?p ?o } }"
                          % ONTOLOGY_GRAPH, await_inference=False).graph
        ontology = next(source.subjects(RDF.type, OWL.Ontology), None)
        if ontology is not None and (ontology, RDF.type, OWL.Ontology) in stored:
            base = _base(kb._db, stored.value(ontology, OWL.versionInfo))
            add, remove = (missing_documentation(stored, source) if base is None
                           else merge(stored, base, source))
            if add or remove:
                kb.add_triples(add, graph=ONTOLOGY_GRAPH, remove=remove)
            _save_base(kb._db, path, version)
        setup.mark(kb._db, step)


def _save_base(db: sqlite3.Connection, path: Path, version: str | None) -> None:
    db.execute(f"CREATE TABLE IF NOT EXISTS {BASE_TABLE} "
               "(id INTEGER PRIMARY KEY CHECK (id = 1), version TEXT, text TEXT NOT NULL)")
    db.execute(f"INSERT OR REPLACE INTO {BASE_TABLE} (id, version, text) VALUES (1, ?, ?)",
               (version, Path(path).read_text(encoding="utf-8")))


def _base(db: sqlite3.Connection, stored_version: rdflib.Literal | None) -> rdflib.Graph | None:
    """The file as the store last took it: its saved text, else the shipped file of the
    stored header's version; None when neither is there."""
    row = None
    if db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?",
                  (BASE_TABLE,)).fetchone():
        row = db.execute(f"SELECT text FROM {BASE_TABLE} WHERE id = 1").fetchone()
    if row is not None:
        return rdflib.Graph().parse(data=row[0], format="turtle")
    shipped = VERSIONS_DIR / f"cassia-{stored_version}.ttl"
    if stored_version is not None and shipped.is_file():
        return rdflib.Graph().parse(shipped, format="turtle")
    return None
