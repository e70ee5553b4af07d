"""Shared fixtures of the client tests (no tests here): ``cassia serve`` as a real process on a
loopback port over a copy of a kitchen-seeded knowledge base; the token is the one the
service generates into its data directory, which the clients find there by themselves."""
from __future__ import annotations

from pathlib import Path

import pytest

from service_process import ServiceProcess, cassia_serve_command, free_port, seeded_copy

__all__ = ["Service", "free_port", "seeded_copy", "service"]

STARTUP_S = 120
TIME_SCALE = 50  # executions run 50x faster than the schedule's seconds: the kitchen in ~3 s


class Service(ServiceProcess):
    """``cassia serve`` in a child process over ``data_dir``; output in ``log_path``."""

    def __init__(self, data_dir: Path, log_path: Path, executor: str = "replay") -> None:
        super().__init__(data_dir, log_path, command=cassia_serve_command(data_dir),
                         startup_s=STARTUP_S, env={
                             "CASSIA_DEVICE_ADAPTERS": "",  # no MQTT broker in these tests
                             "CASSIA_EXECUTOR": executor,  # replay: the schedule's own timeline
                             "CASSIA_EXECUTION_TIME_SCALE": str(TIME_SCALE)})
        self.executor = executor


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    """A running service over its own copy of the seeded kitchen (one per test module)."""
    base = tmp_path_factory.getbasetemp()
    work = tmp_path_factory.mktemp("clients-service")
    svc = Service(seeded_copy(base, work / "data"), work / "serve.log").start()
    try:
        yield svc
    finally:
        svc.stop()


def test_why_an_execution_ended_is_said_when_the_service_gave_a_reason():
    from clients.console import why_ended

    refused = {"type": "execution_finished", "status": "failed", "reason": "ExecutionRefused",
               "detail": "problem.tasks[0].object: 'cup' is not an item of the kitchen"}
    assert why_ended([{"type": "task_started"}, refused]) == \
        ": problem.tasks[0].object: 'cup' is not an item of the kitchen"
    assert why_ended([{"type": "execution_finished", "status": "failed",
                       "failed_tasks": ["3"]}]) == ""
    assert why_ended([]) == ""
