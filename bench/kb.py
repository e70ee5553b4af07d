"""Capability-query latency of the knowledge base vs. plain rdflib on the same data.

For knowledge bases of about 1k, 10k (and with --full 100k) facts - the seeded kitchen plus
synthetic content in a household-like mix: per 100 facts one robot (3 random capabilities,
2 reachable places, 4 quantities) and 15 objects (type, label, mass, width, depth, height) -
time the named query
``queries.actors_with_capability(kb, "Manipulation")`` (subclasses included, available actors
only) and the very same SPARQL text run by rdflib over an in-memory ``rdflib.Graph`` holding
the same triples. Prints p50/p99 in milliseconds and the ratio kb/rdflib (< 1: kb is faster).
Target (issue 2): p50 under 2 ms at 10k facts.

Then a bulk ``INSERT DATA { GRAPH <state> { ... } }`` (the form rdflib's SPARQLUpdateStore.addN
sends) of 500 and 1500 (with --full also 5000) triples through ``kb.update``: the data-only fast
parser against rdflib's parser (``parse_update_slow``) in the same run, parse + apply, with the
ratio slow/fast (> 1: the fast path is faster).

    .venv/bin/python bench/kb.py [--full] [--repeat N]
"""
from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rdflib  # noqa: E402
from rdflib.namespace import RDF  # noqa: E402
from rdflib.plugins.sparql import prepareQuery  # noqa: E402

from ontology import KnowledgeBase, queries  # noqa: E402
from ontology.vocab import CASSIA, DATA, INSTANCES_GRAPH, STATE_GRAPH  # noqa: E402

LEAVES = ["Grasping", "PickAndPlace", "Transport", "Handover", "DoorActuation", "Heating",
          "WaterDispensing", "Navigation", "PersonRobotInteraction", "ObjectDetection",
          "ObjectLocalization", "ActivityRecognition"]
PLACES = ["box_west", "box_east", "table_left", "table_center", "fridge_shelf",
          "left_cupboard_lower", "left_cupboard_middle", "right_cupboard_middle"]
FACTS_PER_UNIT = 100  # one robot (10 triples) and 15 objects (6 triples each)


def grow(kb: KnowledgeBase, facts: int, rng: random.Random) -> None:
    """Add synthetic robots and objects until the store holds about ``facts`` triples."""
    n = max(0, (facts - kb.count()) // FACTS_PER_UNIT)
    triples = []
    for i in range(n):
        for j in range(15):
            o = DATA[f"item{i}_{j}"]
            triples += [(o, RDF.type, CASSIA.GroceryItem),
                        (o, rdflib.RDFS.label, rdflib.Literal(f"item {i}.{j}")),
                        (o, CASSIA.mass, rdflib.Literal(rng.uniform(0.05, 3.0))),
                        (o, CASSIA.width, rdflib.Literal(rng.uniform(0.02, 0.3))),
                        (o, CASSIA.depth, rdflib.Literal(rng.uniform(0.02, 0.3))),
                        (o, CASSIA.height, rdflib.Literal(rng.uniform(0.02, 0.3)))]
        r = DATA[f"robot{i}"]
        triples += [(r, RDF.type, CASSIA.RobotArm),
                    (r, CASSIA.payload, rdflib.Literal(rng.uniform(0.5, 3.0))),
                    (r, CASSIA.gripperOpening, rdflib.Literal(rng.uniform(0.03, 0.2))),
                    (r, CASSIA.reach, rdflib.Literal(rng.uniform(0.4, 1.0))),
                    (r, CASSIA.maxSpeed, rdflib.Literal(rng.uniform(0.1, 0.5)))]
        triples += [(r, CASSIA.hasCapability, CASSIA[c]) for c in rng.sample(LEAVES, 3)]
        triples += [(r, CASSIA.canReach, DATA[p]) for p in rng.sample(PLACES, 2)]
    kb.add_triples(triples, graph=INSTANCES_GRAPH)


def percentiles(samples: list[float]) -> tuple[float, float]:
    q = statistics.quantiles(samples, n=100, method="inclusive")
    return statistics.median(samples) * 1e3, q[98] * 1e3


def timed(fn, repeat: int) -> list[float]:
    fn()  # warm caches
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--full", action="store_true", help="also 100k facts")
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args()
    sizes = [1_000, 10_000] + ([100_000] if args.full else [])
    rng = random.Random(7)
    print(f"{'facts':>8} {'answers':>7} {'kb p50':>8} {'kb p99':>8} {'rdflib p50':>10} "
          f"{'rdflib p99':>10} {'ratio p50':>9}   (ms; ratio = kb / rdflib)")
    for size in sizes:
        kb = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
        grow(kb, size, rng)
        facts = kb.count()
        plain = rdflib.Graph()
        for t in kb.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }").graph:
            plain.add(t)
        answer = queries.actors_with_capability(kb, "Manipulation")
        q = prepareQuery(queries.CAPABLE_SPARQL)
        base = sorted(str(r[0]) for r in plain.query(q, initBindings={
            "cap": CASSIA.Manipulation}))
        assert sorted(str(DATA[a]) for a in answer) == base, "kb and rdflib disagree"
        kb_t = timed(lambda: queries.actors_with_capability(kb, "Manipulation"), args.repeat)
        rd_t = timed(lambda: list(plain.query(q, initBindings={"cap": CASSIA.Manipulation})),
                     max(20, args.repeat // 10) if facts > 50_000 else args.repeat)
        (k50, k99), (r50, r99) = percentiles(kb_t), percentiles(rd_t)
        print(f"{facts:>8} {len(answer):>7} {k50:>8.2f} {k99:>8.2f} {r50:>10.2f} "
              f"{r99:>10.2f} {k50 / r50:>9.2f}")
        kb.close()
    insert_data_bench([500, 1500] + ([5000] if args.full else []))
    return 0


def bulk_insert(n: int) -> str:
    lines = [f'<{DATA}b{i % 97}> <{CASSIA}p{i % 7}> "value {i}"@en .' if i % 3 == 0 else
             f"<{DATA}b{i % 97}> <{CASSIA}p{i % 7}> {i / 8} ." if i % 3 == 1 else
             f"<{DATA}b{i % 97}> <{CASSIA}p{i % 7}> <{DATA}o{i}> ." for i in range(n)]
    return f"INSERT DATA {{ GRAPH <{STATE_GRAPH}> {{\n" + "\n".join(lines) + "\n} }"


def insert_data_bench(sizes: list[int]) -> None:
    """Fast vs rdflib's parser for INSERT DATA, parse + apply, on fresh stores each."""
    from ontology import sparql as ksparql

    print(f"\n{'triples':>8} {'chars':>8} {'fast s':>8} {'rdflib s':>9} {'ratio':>7}   "
          "(INSERT DATA parse + apply; ratio = rdflib / fast)")
    real = ksparql.parse_data_update
    for n in sizes:
        text = bulk_insert(n)
        times = []
        for fast in (True, False):
            kb = KnowledgeBase.open(None, seed=False)
            ksparql.parse_data_update = real if fast else (lambda _text: None)
            try:
                t0 = time.perf_counter()
                kb.update(text)
                times.append(time.perf_counter() - t0)
                assert kb.count(STATE_GRAPH) >= n, "not every triple was stored"
            finally:
                ksparql.parse_data_update = real
                kb.close()
        print(f"{n:>8} {len(text):>8} {times[0]:>8.3f} {times[1]:>9.3f} "
              f"{times[1] / times[0]:>7.1f}")


if __name__ == "__main__":
    sys.exit(main())
