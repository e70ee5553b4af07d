"""Nothing is lost and the service comes back when it is killed (``kill -9``) at the moments
:mod:`test_robust_crash` and :mod:`test_robust_crash2` do not reach: here, the first open of
a new knowledge base."""
from __future__ import annotations

import subprocess
import sys

from ontology import KnowledgeBase
from server.knowledge import KB_FILE

WAIT_S = 120.0  # generous: a bound, never a measure of speed

# A first open of a new store, paused inside owlready2's creation of its tables: after its
# first CREATE TABLE (which commits by itself) and before the commit of the rest.
PAUSED_CREATE = """
import sys, time
from owlready2 import triplelite
from ontology import KnowledgeBase

analyze = triplelite.Graph.analyze

def paused(self, *args, **kwargs):
    if self.filename == ":memory:":  # owlready2's default world, before the store's
        return analyze(self, *args, **kwargs)
    print("PAUSED", flush=True)
    time.sleep(120)

triplelite.Graph.analyze = paused
KnowledgeBase.open(sys.argv[1], seed=False)
"""


def test_a_store_killed_while_it_was_being_created_opens_afresh(tmp_path):
    # The file was left holding owlready2's first table alone, empty: every later open (so
    # every start of the service) failed with "'NoneType' object is not subscriptable".
    path = tmp_path / KB_FILE
    child = subprocess.Popen([sys.executable, "-c", PAUSED_CREATE, str(path)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "PAUSED"
        assert path.stat().st_size > 0  # the half-made file is there
    finally:
        child.kill()
        child.wait(timeout=WAIT_S)
    kb = KnowledgeBase.open(path, seed=False)
    try:
        assert kb.count("http://cassia.dev/graph/ontology") > 0  # the ontology was loaded
    finally:
        kb.close()
