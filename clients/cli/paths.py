"""Output locations given on the command line, checked before any work starts.

A run refused at once is better than one that fails to write its result after minutes of
simulation, or after it has started (and seeded) a service. Each check says why a path
cannot be written, or None; the commands print it with the option's name (exit 2).
"""
from __future__ import annotations

import os
from pathlib import Path


def directory_problem(path: Path) -> str | None:
    """Why ``path`` cannot be, or be made, a directory to write in (None: it can)."""
    if path.exists():
        if not path.is_dir():
            return "not a directory"
        return None if os.access(path, os.W_OK | os.X_OK) else "not writable"
    return _unmakeable(path)


def file_problem(path: Path) -> str | None:
    """Why a file cannot be written at ``path`` (its missing directories made first)."""
    if path.is_dir():
        return "is a directory"
    if path.exists():
        return None if os.access(path, os.W_OK) else "not writable"
    return _unmakeable(path)


def _unmakeable(path: Path) -> str | None:
    """Why ``path``, which does not exist, cannot be made in its nearest existing ancestor."""
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"cannot be made: {ancestor} is not a directory"
    if not os.access(ancestor, os.W_OK | os.X_OK):
        return f"cannot be made: {ancestor} is not writable"
    return None
