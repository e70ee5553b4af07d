"""Audit of the ``cassia`` command and the Python clients as a script would use them: answers
that are not the service's (garbage, wrong shapes, redirects), a silent event stream, the
``wait`` of the suitability calls, empty ids and bad URLs, ``--json`` always JSON, Ctrl-C
while starting or while CP-SAT searches, a closed stdout, bad paths found before the work,
and a description in every ``--help``."""
from __future__ import annotations

import argparse
import http.server
import inspect
import json
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import pytest

import clients.cli
from clients.cli import build_parser, main
from clients.client import AsyncCassiaClient, CassiaClient, CassiaError
from server.schemas.suitability import Building
from test_clients_support import service  # noqa: F401

BUILDING = {"status": "building", "object": "pasta", "resolution": 0.05, "stage": "reach",
            "stages_done": 1, "stages": 4, "fraction": 0.25}
EXECUTION = {"id": "ex1", "request": "r1", "recipe": "unpack_groceries", "status": "running",
             "tasks": {}, "schedule": {}}


class _NotTheService(http.server.BaseHTTPRequestHandler):
    """Answers by path: what a proxy, another program or a broken service might send."""

    protocol_version = "HTTP/1.1"
    slow_s = 1.5  # how long /suitability/point holds its answer back (its ?wait=)

    def _send(self, code: int, body: bytes, ctype: str = "application/json") -> None:
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        path = self.path.partition("?")[0]
        if path == "/actors":
            self._send(200, b"\xff<html>not JSON</html>", "text/html")
        elif path == "/state":
            self._send(200, json.dumps({"hello": 1}).encode())
        elif path == "/executions":
            self._send(200, json.dumps([1, 2]).encode())
        elif path == "/executions/ex1":
            self._send(200, json.dumps(EXECUTION).encode())
        elif path == "/executions/ex1/events":  # the stream opens, then nothing ever comes
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.end_headers()
            self.wfile.flush()
            self.server.silent.wait(60)  # type: ignore[attr-defined]
        elif path == "/health":
            self.send_response(302)
            self.send_header("Location", "/elsewhere")
            self.send_header("Content-Length", "0")
            self.end_headers()
        elif path == "/suitability/point":
            time.sleep(self.slow_s)
            self._send(202, json.dumps(BUILDING).encode())
        else:
            self._send(204, b"")

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def fake() -> Iterator[str]:
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _NotTheService)
    server.daemon_threads = True
    server.silent = threading.Event()  # type: ignore[attr-defined]
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_port}"
    finally:
        server.silent.set()  # type: ignore[attr-defined]
        server.shutdown()
        server.server_close()


@pytest.fixture
def cli(capsys, monkeypatch):
    for name in ("CASSIA_URL", "CASSIA_API_TOKEN", "CASSIA_DATA_DIR"):
        monkeypatch.delenv(name, raising=False)

    def run(*args: str) -> tuple[int, str, str]:
        code = main(list(args))
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def test_answers_that_are_not_the_services_are_cassia_errors(fake, cli):
    with CassiaClient(fake, token="t", timeout=10) as client:
        for call, status in ((client.actors.list, 200), (client.state, 200),
                             (client.executions, 200), (client.health, 302),
                             (lambda: client.execution("gone"), 204)):
            with pytest.raises(CassiaError) as err:
                call()
            assert err.value.status == status, err.value
            assert not err.value.unreachable
    # The command says so on one line and exits 1 (the work failed), without a traceback.
    for args in (("actors",), ("state", "--json"), ("executions",)):
        code, out, err = cli(*args, "--url", fake)
        assert code == 1 and out == "", (args, err)
        assert len(err.strip().splitlines()) == 1 and "not the Cassia service's" in err, err


def test_empty_ids_bad_urls_and_timeouts_are_bad_input(fake, cli):
    with CassiaClient(fake, token="t") as client:
        for call in (lambda: client.actors.get(""), lambda: client.execution(""),
                     lambda: client.request_service("")):
            with pytest.raises(ValueError, match="empty"):
                call()
    for bad in ("http://[::1", "ftp://example.org", "no url"):
        with pytest.raises(ValueError):
            CassiaClient(bad)
        code, _, err = cli("state", "--url", bad)
        assert code == 2 and "--url" in err and len(err.strip().splitlines()) == 1, err
    for args in (("actors", "offline", ""), ("executions", "show", ""),
                 ("services", "request", " "), ("state", "--timeout", "1e400")):
        with pytest.raises(SystemExit) as exit_:
            cli(*args, "--url", fake)
        assert exit_.value.code == 2, args


def test_a_silent_event_stream_ends_in_a_timeout_not_a_hang(fake):
    for method in (CassiaClient.follow, CassiaClient.execution_events,
                   AsyncCassiaClient.follow, AsyncCassiaClient.execution_events):
        default = inspect.signature(method).parameters["idle_timeout"].default
        assert default is not None and 15 < default < math.inf  # > the service's 15 s ping
    with CassiaClient(fake, timeout=5) as client:
        with pytest.raises(CassiaError) as err:
            list(client.execution_events("ex1", idle_timeout=0.5))
    assert err.value.unreachable and "timed out" in str(err.value)


@pytest.mark.anyio
@pytest.mark.parametrize("anyio_backend", ["asyncio"])
async def test_async_silent_stream_and_wait(fake, anyio_backend):
    async with AsyncCassiaClient(fake, timeout=0.5) as client:
        with pytest.raises(CassiaError) as err:
            [e async for e in client.follow("/executions/ex1/events", idle_timeout=0.5)]
        assert err.value.unreachable
        # ``wait`` s the service may take are added to the read timeout (0.5 s here).
        answer = await client.suitability_point(0.0, 0.0, 1.0, wait=30)
    assert answer == Building(**BUILDING)


def test_wait_extends_the_read_timeout(fake):
    with CassiaClient(fake, timeout=0.5) as client:
        assert client.suitability_point(0.0, 0.0, 1.0, wait=30) == Building(**BUILDING)
        with pytest.raises(CassiaError) as err:  # without wait the 0.5 s read timeout holds
            client.suitability_point(0.0, 0.0, 1.0)
    assert err.value.unreachable


def test_sparql_json_is_json_for_graphs_and_xml_for_graphs_too(service, cli):  # noqa: F811
    describe = "DESCRIBE <http://cassia.dev/data#sugar>"
    code, out, err = cli("sparql", describe, "--json", "--url", service.url)
    assert code == 0, err
    assert any(node.get("@id") == "http://cassia.dev/data#sugar" for node in json.loads(out))
    code, out, err = cli("sparql", describe, "--format", "xml", "--url", service.url)
    assert code == 0 and "<rdf:RDF" in out, err
    code, out, err = cli("sparql", "ASK { ?s ?p ?o }", "--format", "xml", "--url", service.url)
    assert code == 0 and "<boolean>true</boolean>" in out, err
    code, out, err = cli("sparql", "ASK { ?s ?p ?o }", "--json", "--format", "csv",
                         "--url", service.url)
    assert code == 2 and out == "" and "--format csv" in err


def test_ctrl_c_while_the_command_starts(cli, monkeypatch):
    def interrupted() -> None:
        raise KeyboardInterrupt
    monkeypatch.setattr(clients.cli, "build_parser", interrupted)
    try:
        code, out, err = cli("services")
    except KeyboardInterrupt:
        pytest.fail("a Ctrl-C while the command starts escaped main(): a traceback")
    assert code == 130 and err == "interrupted\n"
    # The window before main() is short: importing the package loads none of the heavy parts.
    probe = subprocess.run([sys.executable, "-c", "import sys, clients.cli; print(sorted("
                            "m for m in ('httpx', 'numpy', 'pydantic', 'rdflib') "
                            "if m in sys.modules))"], capture_output=True, text=True, timeout=60)
    assert probe.stdout.strip() == "[]", probe.stdout + probe.stderr


def _hard_problem() -> dict:
    """Forty tasks on four robots that all can do them: CP-SAT does not prove it optimal
    within a minute."""
    from planner import load_scenario
    rng = random.Random(3)
    problem = load_scenario("kitchen-sim1").to_dict()
    places = list(problem["locations"])
    for robot in problem["robots"]:
        robot.update(reach=places, capabilities=["PickAndPlace"], speed=0.3)
    problem["tasks"] = [{"id": str(i), "capability": "PickAndPlace",
                         "duration": round(rng.uniform(5, 60), 1),
                         "location": rng.choice(places), "predecessors": []}
                        for i in range(40)]
    return problem


def test_ctrl_c_stops_an_exact_search_instead_of_answering_its_best_so_far():
    pytest.importorskip("ortools")
    from planner import Problem, plan
    problem = Problem.from_dict(_hard_problem())

    def interrupt_once_searching() -> None:
        # Once the search thread runs (is_alive: started, not merely listed, as it is while
        # Thread.start() is still setting it up) and the caller waits on it: a Ctrl-C inside
        # Thread.start() itself, a window of microseconds for a person, is not what this tests.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any(
                t.name == "cp-sat" and t.is_alive() for t in threading.enumerate()):
            time.sleep(0.05)
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_once_searching, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        plan(problem, "exact", time_limit_s=50)
    assert not any(t.name == "cp-sat" for t in threading.enumerate())  # the search stopped


def test_a_closed_stdout_is_no_failure_to_report(tmp_path):
    read, write = os.pipe()
    os.close(read)  # nobody reads: the first write fails with EPIPE
    try:
        proc = subprocess.run([sys.executable, "-m", "clients.cli", "plan", "--scenario",
                               "kitchen-sim1", "--method", "greedy", "--json"],
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=120,
                              cwd=tmp_path)
    finally:
        os.close(write)
    assert proc.returncode == 1 and proc.stderr == ""


def test_bad_output_and_data_paths_are_bad_input_before_any_work(cli, tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    a_dir = tmp_path / "chart.png"
    a_dir.mkdir()
    for args, word in ((("kb", "query", "ASK { ?s ?p ?o }", "--data", str(a_file)), "--data"),
                       (("simulate", "--suitability", str(a_file)), "--suitability"),
                       (("simulate", "--gantt", str(a_dir)), "--gantt")):
        code, out, err = cli(*args)
        assert code == 2 and word in err and out == "", (args, err)
    assert a_file.read_text() == "x"


def test_every_command_and_action_explains_itself_in_its_help():
    def parsers(parser: argparse.ArgumentParser, name: str):
        yield name, parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub, child in action.choices.items():
                    yield from parsers(child, f"{name} {sub}")
    found = dict(parsers(build_parser(), "cassia"))
    assert {"cassia actors offline", "cassia services request", "cassia kb query"} <= set(found)
    missing = [name for name, parser in found.items() if not parser.description]
    assert not missing, missing
