"""The web page following a real physics execution: with the service's default executor the
kitchen runs in pybullet and the suitability stage hands task 9 over from M1 to M2 (paper §5,
Table 4a "M1+M2"); the live Gantt chart splits that task's bar into one hatched segment per
agent when the handover event arrives."""
from __future__ import annotations

from pathlib import Path

import pytest

from test_clients_support import Service, seeded_copy
from test_web_page import CHROMIUM, SERVICE, browser, open_page  # noqa: F401

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")


@pytest.fixture(scope="module")
def physics_service(tmp_path_factory):
    work = tmp_path_factory.mktemp("web-physics")
    svc = Service(seeded_copy(tmp_path_factory.getbasetemp(), work / "data"),
                  work / "serve.log", executor="auto").start()
    try:
        yield svc
    finally:
        svc.stop()


def test_live_gantt_splits_the_handed_over_task(browser, physics_service):  # noqa: F811
    with open_page(browser, physics_service.url, timeout=120_000) as page:
        page.fill("#token", physics_service.token)
        page.click("#token-form button")
        page.click(f"[data-service={SERVICE}] button.request")
        page.wait_for_selector("#request-status[data-final]")
        assert page.get_attribute("#request-status", "data-final") == "succeeded"
        segments = page.eval_on_selector_all(
            "#gantt .bar.handover[data-task='9']",
            "ns => ns.map(n => [n.dataset.robot, [...n.classList]])")
        assert [robot for robot, _ in segments] == ["M1", "M2"]
        assert all("done" in classes for _, classes in segments)
        assert page.query_selector("#gantt .handover-link") is not None
