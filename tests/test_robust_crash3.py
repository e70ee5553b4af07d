"""Nothing is lost and the service comes back when it is killed (``kill -9``) at the moments
:mod:`test_robust_crash` and :mod:`test_robust_crash2` do not reach: here, the first open of
a new knowledge base, a suitability build writing its maps, and a write killed before its
reasoning run."""
from __future__ import annotations

import os
import subprocess
import sys
import threading

import httpx
import pytest

from ontology import KnowledgeBase, reasoning
from server.knowledge import KB_FILE
from service_process import uvicorn_factory_command
from test_robust_crash import poll
from test_robust_support import Service, robust_seeded_kb, seeded_data_dir  # noqa: F401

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


# The service with a suitability build that writes half its file and stops there: a build
# (a process of its own) killed while it saved. The module is imported by the build's
# process too (it holds the build function), so the pause is in effect there.
PAUSED_SAVE_APP = """
import time
import numpy as np
from server.app import create_app
from server.suitability_cache import LAYERS, MapSet, SuitabilityMaps

def half_save(file, **arrays):
    file.write(b"PK half a map set")
    file.flush()
    print("PAUSED", flush=True)
    time.sleep(120)

np.savez_compressed = half_save

def tiny(key, on_stage=lambda i: None):
    layer = {name: np.zeros((2, 2, 2), np.float32) for name in LAYERS}
    return MapSet(key, (0.0, 0.0, 0.0), key.resolution, (2, 2, 2), (0.1, 0.1, 0.1),
                  np.zeros((2, 2, 2), bool), {"M0": layer})

def app():
    made = create_app()
    made.state.suitability = SuitabilityMaps(made.state.settings.data_dir / "suitability",
                                             build=tiny)
    return made
"""


def _writer_alive(tmp) -> bool:
    """Whether the process named in a temporary file's name (``.NAME.PID.tmp``) runs."""
    try:
        os.kill(int(tmp.suffixes[-2][1:]), 0)
    except ProcessLookupError:
        return False
    return True


def test_a_suitability_build_killed_while_saving_leaves_no_file_behind(
        tmp_path, robust_seeded_kb):  # noqa: F811
    # Its temporary file stayed in DATA_DIR/suitability for good, as big as a map set.
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    (tmp_path / "paused_save_app.py").write_text(PAUSED_SAVE_APP)
    path = os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH")) if p)
    svc = Service(data, tmp_path / "service.log", PYTHONPATH=path)
    svc.command = uvicorn_factory_command("paused_save_app:app")
    svc.start()
    maps = data / "suitability"  # where README says the maps are kept
    try:
        r = httpx.get(f"{svc.url}/suitability/M0", timeout=WAIT_S)
        assert r.status_code == 202, r.text  # building
        poll(lambda: "PAUSED" in svc.log(), WAIT_S)
        assert [p.suffix for p in maps.iterdir()] == [".tmp"]  # half written
    finally:
        svc.kill()
    # The build follows its service within a second; then its file is a dead one's.
    poll(lambda: not any(_writer_alive(p) for p in maps.iterdir()), WAIT_S, 0.2)
    svc.command = Service(data, tmp_path / "service.log").command  # the plain app again
    svc.start()
    try:
        assert list(maps.iterdir()) == []
    finally:
        svc.stop()


# A write through the knowledge base, then kill -9 of the writer before any reasoning run.
KILLED_AFTER_WRITE = """
import json, os, signal, sys
from ontology import KnowledgeBase, crud
kb = KnowledgeBase.open(sys.argv[1], seed=False)
crud.create(kb, sys.argv[2], json.loads(sys.argv[3]))
os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("kind, record, waits", [
    ("object", {"id": "crash_mug", "type": "Item", "mass": 0.3}, False),  # plain facts
    ("capability", {"id": "Crashing", "parents": ["Operation"]}, True),  # a class axiom
])
def test_rest_reads_after_a_killed_write_wait_for_the_reasoner_only_for_axioms(
        tmp_path, robust_seeded_kb, monkeypatch, kind, record, waits):  # noqa: F811
    # On start the last axiom change was unknown: after a kill -9 during writes of plain
    # facts every REST read (GET /objects...) waited out the whole first reasoner run.
    import json
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    child = subprocess.run([sys.executable, "-c", KILLED_AFTER_WRITE, str(data / KB_FILE),
                            kind, json.dumps(record)], timeout=WAIT_S)
    assert child.returncode == -9
    release = threading.Event()
    real = reasoning.run_reasoner

    def held(*args, **kwargs):  # the run the restart starts waits until the test ends
        release.wait(WAIT_S)
        return real(*args, **kwargs)
    monkeypatch.setattr(reasoning, "run_reasoner", held)
    kb = KnowledgeBase.open(data / KB_FILE, seed=True, reasoner="owlrl")
    try:
        assert kb.stale  # the killed write was kept, its run never came
        kb.auto_reason(delay_s=0.0, max_delay_s=0.0, wait_s=WAIT_S)
        done = threading.Event()
        threading.Thread(target=lambda: (kb.wait_fresh(terminology_only=True), done.set()),
                         daemon=True).start()
        # a REST read returns at once, or waits for the held run (a bound, not a measure)
        assert done.wait(2.0 if waits else 20.0) is not waits
    finally:
        release.set()
        kb.close()
