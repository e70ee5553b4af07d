"""The ``cassia`` command on bad arguments, missing files, malformed JSON or non-UTF-8 files,
unwritable outputs and an unreachable service: exit code 2 (bad input) or 3 (unreachable)
with a short message on stderr, never a traceback (each run is a real subprocess)."""
from __future__ import annotations

import http.server
import socket
import subprocess
import sys
import threading

import pytest


def cassia(*args: str, cwd=None, timeout: float = 120) -> subprocess.CompletedProcess:
    # In a scratch directory: a command that got past its checks must not write ./data or
    # ./artifacts into the work tree.
    return subprocess.run([sys.executable, "-m", "clients.cli", *args], capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=cwd)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli-files")
    (d / "truncated.json").write_text('{"robots": [')
    (d / "list.json").write_text("[1, 2]")
    (d / "binary.json").write_bytes(b"\xff\xfe\x00{")
    (d / "binary.rq").write_bytes(b"SELECT \xff")
    return d


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cases(d) -> list[tuple[tuple[str, ...], int, str]]:
    """(arguments, exit code, a word the message must contain)."""
    dead = f"http://127.0.0.1:{closed_port()}"
    return [
        (("plan", str(d / "missing.json")), 2, "missing.json"),
        (("plan", str(d / "truncated.json")), 2, "not JSON"),
        (("plan", str(d / "list.json")), 2, "object"),
        (("plan", str(d / "binary.json")), 2, "UTF-8"),
        (("plan", str(d)), 2, "cannot read"),
        (("plan", "--scenario", "kitchen-sim1", "--time-limit", "-3"), 2, "--time-limit"),
        # a missing directory is made; one under a file cannot be
        (("plan", "--scenario", "kitchen-sim1", "--gantt", str(d / "list.json" / "g.png")),
         2, "--gantt"),
        (("sparql", "--file", str(d / "missing.rq"), "--url", dead), 2, "missing.rq"),
        (("sparql", "--file", str(d / "binary.rq"), "--url", dead), 2, "UTF-8"),
        (("sparql", "SELECT * WHERE { ?s ?p ?o }", "--url", dead), 3, "unreachable"),
        (("services", "--url", dead), 3, "unreachable"),
        (("services", "--url", dead, "--timeout", "-1"), 2, "--timeout"),
        (("services", "request", "unpack_groceries_service", "--url", dead, "--token", "t"),
         3, "unreachable"),
        (("state", "--url", dead), 3, "unreachable"),
        (("state", "--at", "yesterday", "--url", dead), 2, "--at"),
        (("actors", "offline", "M1", "--url", dead, "--token", "t"), 3, "unreachable"),
        (("serve", "--port", "99999"), 2, "port"),
        (("demo", "--port", "-5"), 2, "--port"),
        (("demo", "--speed", "0"), 2, "--speed"),
        (("simulate", "--scenario", "nope"), 2, "nope"),
        (("nosuch",), 2, "invalid choice"),
    ]


def test_bad_input_and_unreachable_service_get_exit_2_or_3_without_traceback(files):
    wrong = []
    for args, code, word in cases(files):
        run = cassia(*args, cwd=files)
        err = run.stderr.strip()
        last = err.splitlines()[-1] if err else ""
        if (run.returncode != code or "Traceback" in run.stderr or word not in err
                or len(last) > 300):
            wrong.append(f"cassia {' '.join(args)} -> {run.returncode}: {run.stderr[-600:]}")
    assert not wrong, "\n\n".join(wrong)


class _HtmlOnly(http.server.BaseHTTPRequestHandler):
    def do_GET(self):  # noqa: N802 - http.server's naming
        body = b"<!DOCTYPE html>\n<html>\n<body>\n<h1>Not here</h1>\n</body>\n</html>\n"
        self.send_response(404)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


def test_another_server_answering_html_gets_one_line(tmp_path):
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _HtmlOnly)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        run = cassia("services", "--url", f"http://127.0.0.1:{server.server_port}",
                     cwd=tmp_path)
    finally:
        server.shutdown()
        server.server_close()
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "404" in run.stderr
