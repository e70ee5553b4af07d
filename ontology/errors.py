"""The one exception family of the knowledge base.

Every bad input (malformed ontology or query, unknown class/property/individual, wrong datatype,
timeout) raises a :class:`KnowledgeError` whose ``term`` names the offending term or field; the
store is unchanged afterwards.
"""
from __future__ import annotations


class KnowledgeError(Exception):
    """Bad input to the knowledge base. ``term`` is the offending term or field, if any."""

    def __init__(self, message: str, term: str | None = None) -> None:
        super().__init__(message)
        self.term = term


class SparqlSyntaxError(KnowledgeError):
    """A SPARQL query or update that does not parse."""


class QueryTimeout(KnowledgeError):
    """A query or update that ran past its ``timeout_s``; nothing was changed."""


class UpdateTooLarge(KnowledgeError):
    """An update longer than the caller's limit for rdflib's (slow) parser, and not one of
    the data-only forms (INSERT DATA / DELETE DATA) the fast parser takes."""
