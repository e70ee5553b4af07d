"""Write a freshly seeded store's graphs as N-Triples for the OWL API harness:
DIR/asserted.nt (ontology + instances), DIR/inferred.nt, DIR/all.nt (every graph)."""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from ontology import INFERRED_GRAPH, INSTANCES_GRAPH, ONTOLOGY_GRAPH, KnowledgeBase

ALL = "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }"


def main(out: Path, reasoner: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        kb = KnowledgeBase.open(Path(tmp) / "kb.sqlite3", seed=True, reasoner=reasoner)
        try:
            for name, graphs in (("asserted", [ONTOLOGY_GRAPH, INSTANCES_GRAPH]),
                                 ("inferred", [INFERRED_GRAPH]), ("all", [])):
                g = kb.query(ALL, default_graph_uris=graphs).graph
                g.serialize(out / f"{name}.nt", format="nt", encoding="utf-8")
                print(f"{name}.nt: {len(g)} triples")
        finally:
            kb.close()


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "owlrl")
