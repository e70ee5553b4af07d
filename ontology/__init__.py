"""Cassia's knowledge: a KnowRob-like OWL ontology and the persistent knowledge base over it.

Paper section 3: actors' capabilities are properties, structured hierarchically from two
roots (information, operation); the environment state is context; all stored in OWL.

- :class:`KnowledgeBase` (``kb.py``): open/close, SPARQL query/update, graphs, reasoning.
- ``queries``: named capability queries; ``state``: live state, history, executed actions;
  ``crud``: plain-dict create/read/update/delete; ``seed``: the evaluation kitchen.
"""
from . import crud, queries, state, terms
from .errors import KnowledgeError, QueryTimeout, SparqlSyntaxError, UpdateTooLarge
from .kb import STORE_FILE, KnowledgeBase
from .vocab import (CASSIA, DATA, GRAPHS, HISTORY_GRAPH, INFERRED_GRAPH, INSTANCES_GRAPH,
                    ONTOLOGY_GRAPH, STATE_GRAPH)

__all__ = ["KnowledgeBase", "STORE_FILE", "KnowledgeError", "SparqlSyntaxError", "QueryTimeout",
           "UpdateTooLarge", "CASSIA",
           "DATA", "GRAPHS", "ONTOLOGY_GRAPH", "INSTANCES_GRAPH", "INFERRED_GRAPH",
           "STATE_GRAPH", "HISTORY_GRAPH", "crud", "queries", "state", "terms"]
