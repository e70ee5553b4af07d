"""SPARQL 1.1 Query Results XML Format (https://www.w3.org/TR/rdf-sparql-XMLres/).

rdflib's serializer cannot be used: it hands each literal to SAX's ``characters()``, which
writes nothing for a value that is false in Python, so ``0``, ``0.0``, ``0e0`` and ``false``
went out as empty literals (Jena then read ``""^^xsd:integer``); and it writes a carriage
return raw, which every XML parser reads back as a line feed (XML 1.0 §2.11).
"""
from __future__ import annotations

import re
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from rdflib import BNode, Literal, URIRef

NAMESPACE = "http://www.w3.org/2005/sparql-results#"
_TEXT = {"\r": "&#13;"}  # besides & < >; a raw CR would be read back as LF
_ATTR = {"\r": "&#13;", "\n": "&#10;", "\t": "&#9;"}  # attribute values are normalized too


# What XML 1.0 cannot carry at all, not even as a character reference (§2.2).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


class NotRepresentable(ValueError):
    """A value holds a character that XML 1.0 cannot carry."""


def check_text(value: str) -> None:
    """:class:`NotRepresentable` when ``value`` holds a character XML 1.0 cannot carry."""
    bad = _NOT_XML.search(value)
    if bad:
        raise NotRepresentable(f"a value holds U+{ord(bad.group()):04X}, which XML 1.0 cannot "
                               f"carry")


def _text(value: str) -> str:
    check_text(value)
    return escape(value, _TEXT)


def _term(term: Any) -> str:
    if isinstance(term, URIRef):
        return f"<uri>{_text(str(term))}</uri>"
    if isinstance(term, BNode):
        return f"<bnode>{_text(str(term))}</bnode>"
    if isinstance(term, Literal):
        if term.language:
            attrs = f" xml:lang={quoteattr(term.language, _ATTR)}"
        elif term.datatype is not None:
            attrs = f" datatype={quoteattr(str(term.datatype), _ATTR)}"
        else:
            attrs = ""
        return f"<literal{attrs}>{_text(str(term))}</literal>"
    raise TypeError(f"not an RDF term: {term!r}")


def serialize(result: Any) -> bytes:
    """A SELECT or ASK ``rdflib.query.Result`` as SPARQL XML results, UTF-8."""
    parts = ['<?xml version="1.0" encoding="utf-8"?>\n', f'<sparql xmlns="{NAMESPACE}">']
    if result.type == "ASK":
        parts.append(f"<head/><boolean>{'true' if result.askAnswer else 'false'}</boolean>")
    else:
        names = [str(v) for v in result.vars]
        parts.append("<head>" + "".join(f"<variable name={quoteattr(n, _ATTR)}/>"
                                        for n in names) + "</head><results>")
        for row in result:
            parts.append("<result>")
            for name, term in zip(names, row):
                if term is not None:  # unbound: no binding element
                    parts.append(f"<binding name={quoteattr(name, _ATTR)}>{_term(term)}</binding>")
            parts.append("</result>")
        parts.append("</results>")
    parts.append("</sparql>\n")
    return "".join(parts).encode("utf-8")
