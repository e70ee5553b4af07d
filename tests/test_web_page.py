"""The web page in a real browser: Debian's chromium, headless, driven by Playwright, against a
real ``cassia serve`` process. Load the page and see the kitchen as the knowledge base has it,
click an element for its facts, request the unpacking service and watch the Gantt bars fill in
from the event stream while the objects move, run a SPARQL query and see its rows. Screenshots
go to ``artifacts/`` (kept by CI) and to ``docs/images/web-page.png`` (the README's picture)
when that is missing or ``CASSIA_UPDATE_DOCS_IMAGES=1``."""
from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import pytest

from clients.cli.demo import new_delivery
from clients.client import CassiaClient
from test_clients_support import Service, seeded_copy, service  # noqa: F401

CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")
SERVICE = "unpack_groceries_service"


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # Playwright cannot download its own browsers here: use Debian's chromium.
        b = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        try:
            yield b
        finally:
            b.close()


@contextmanager
def open_page(browser, url: str, *, height: int = 1100, timeout: int = 90_000,
              width: int = 1280):
    """The service's web page at ``url``, loaded and ready; on leaving, its browser context
    is closed and the test fails if the page raised an uncaught script error. ``timeout``
    (ms) is generous: the machine running the suite may be loaded."""
    context = browser.new_context(viewport={"width": width, "height": height})
    page = context.new_page()
    page.set_default_timeout(timeout)
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        page.goto(url + "/")
        page.wait_for_selector("body[data-ready]")
        assert page.get_attribute("body", "data-ready") == "yes"
        yield page
    finally:
        context.close()
    assert errors == []  # no uncaught script error on the page


@pytest.fixture
def page(browser, service):
    with open_page(browser, service.url) as page:
        yield page


def test_kitchen_shows_what_the_knowledge_base_says(page, service):
    with CassiaClient(service.url) as c:
        surfaces, objects, state = c.surfaces.list(), c.objects.list(), c.state()
    drawn = set(page.eval_on_selector_all("[data-kind=surface]", "ns => ns.map(n => n.dataset.id)"))
    placed = {s.id for s in surfaces if s.position}
    assert placed <= drawn and "table" in drawn  # the table is placed from its parts
    for robot in ("CAPDI", "M0", "M1", "M2"):
        assert page.locator(f"[data-kind=actor][data-id={robot}]").count() == 1
    for o in objects:
        assert page.get_attribute(f"[data-kind=object][data-id={o.id}]", "data-surface") == \
            state.objects[o.id].surface
    page.click("[data-kind=actor][data-id=CAPDI]")
    page.wait_for_selector("#details .caps")  # the capabilities come from their own requests
    details = page.inner_text("#details")
    assert "actor CAPDI" in details and "Transport" in details and "MobileManipulator" in details


OVERLAPS = """() => {
    const boxes = [...document.querySelectorAll("#kitchen text")]
      .map((t) => [t.textContent, t.getBoundingClientRect()]).filter(([, r]) => r.width > 0);
    const out = [];
    boxes.forEach(([a, p], i) => boxes.slice(i + 1).forEach(([b, q]) => {
      if (p.left < q.right && q.left < p.right && p.top < q.bottom && q.top < p.bottom)
        out.push([a, b]);
    }));
    return out;
}"""


def test_shelves_one_above_another_are_apart_and_no_names_overlap(page, service):
    # The left cupboard's two shelves share one spot seen from above: each gets its own band.
    lower, middle = (page.locator(f"[data-kind=surface][data-id=left_cupboard_{s}] rect")
                     .bounding_box() for s in ("lower", "middle"))
    assert lower["x"] == middle["x"] and lower["width"] == middle["width"]
    assert middle["y"] + middle["height"] <= lower["y"] + 2  # the higher at the back (2: strokes)
    page.click("[data-kind=surface][data-id=left_cupboard_lower]")
    assert page.inner_text("#details").startswith("surface left_cupboard_lower\n")
    assert_names_apart(page, service)  # the groceries still in the box


def assert_names_apart(page, service) -> None:
    """No surface's or object's name is drawn over another's, and every object is drawn
    inside the outline of the surface it is on, once the objects' moves have ended."""
    page.wait_for_function("document.getAnimations().every((a) => a.playState !== 'running')")
    assert page.evaluate(OVERLAPS) == []
    with CassiaClient(service.url) as c:
        where = c.state().objects
        objects = [o.id for o in c.objects.list()]
    for obj, surface in ((o, where[o].surface) for o in objects):
        outline = page.locator(f"[data-kind=surface][data-id={surface}] rect")
        if outline.count() == 0:
            continue  # a location: a point
        s = outline.bounding_box()
        box = page.locator(f"[data-kind=object][data-id={obj}] rect").bounding_box()
        assert s["x"] <= box["x"] and box["x"] + box["width"] <= s["x"] + s["width"], obj
        assert s["y"] <= box["y"] and box["y"] + box["height"] <= s["y"] + s["height"], obj


def test_recording_where_an_object_is_now(page, service):
    page.fill("#token", service.token)
    page.click("#token-form button")
    with CassiaClient(service.url) as c:
        was = c.state().objects["pasta"]
    page.click("[data-kind=object][data-id=pasta]")
    assert page.locator("#move-to").input_value() == was.surface  # where it is now
    try:
        page.select_option("#move-to", "table")
        page.click("#move-object button")
        page.wait_for_function("document.querySelector('[data-kind=object][data-id=pasta]')"
                               ".dataset.surface === 'table'")
        page.wait_for_selector("#move-to:enabled")  # the details show the move
        assert "on table" in page.inner_text("#details")
        assert page.locator("#move-to").input_value() == "table"
        with CassiaClient(service.url) as c:
            now = c.state().objects["pasta"]
        assert (now.relation, now.surface) == ("on", "table")
    finally:
        page.select_option("#move-to", "box")
        page.click("#move-object button")
        page.wait_for_function("document.querySelector('[data-kind=object][data-id=pasta]')"
                               ".dataset.surface === 'box'")
    with CassiaClient(service.url) as c:
        back = c.state().objects["pasta"]
    assert (back.relation, back.surface) == ("inside", "box")  # a box holds things inside


def test_taking_an_actor_offline_recolours_it(page, service):
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.click("[data-kind=actor][data-id=M2]")
    page.click("#toggle-availability")
    m2 = page.locator("[data-kind=actor][data-id=M2]")
    is_down = "document.querySelector('[data-id=M2]').classList.contains('unavailable')"
    try:
        page.wait_for_function(is_down)
        page.wait_for_selector("#toggle-availability:enabled:text('Bring online')")
        with CassiaClient(service.url) as c:
            assert c.state().actors["M2"] is False
    finally:
        page.click("#toggle-availability")
    page.wait_for_function("document.querySelector('[data-id=M2]').classList.contains('available')")
    assert "available" in m2.get_attribute("class").split()


def test_composition_shows_who_and_why(page, service):
    with CassiaClient(service.url) as c:
        composition = c.composition(SERVICE)
    page.click(f"[data-service={SERVICE}] button.why")
    page.wait_for_selector("table.composition tbody tr")
    rows = page.eval_on_selector_all("table.composition tbody tr",
                                     "rs => rs.map(r => [...r.cells].map(c => c.textContent))")
    assert [(r[0], r[2]) for r in rows] == [(t.task, t.chosen or "nobody")
                                            for t in composition.tasks]


def test_a_wrong_token_is_told_at_once_and_not_kept(page, service):
    # The field used to keep any token and say "token kept"; a wrong one showed only at the
    # first refused request. The page now asks the service (GET /token) when it is given one.
    page.fill("#token", service.token + "x")
    page.click("#token-form button")
    page.wait_for_function("document.querySelector('#token-status').textContent"
                           ".includes('refuses this token')")
    assert "403" in page.inner_text("#token-status")
    assert page.evaluate("sessionStorage.getItem('cassia-api-token')") is None
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.wait_for_function("document.querySelector('#token-status').textContent"
                           " === 'token kept for this tab'")
    assert page.evaluate("sessionStorage.getItem('cassia-api-token')") == service.token
    page.reload()  # a kept token is checked again when the page opens
    page.wait_for_function("document.querySelector('#token-status').textContent"
                           " === 'token kept for this tab'")


def test_request_without_token_is_refused_on_the_page(page):
    page.click(f"[data-service={SERVICE}] button.request")
    page.wait_for_function("document.querySelector('#request-status').textContent.includes('401')")
    assert page.locator("#gantt .bar").count() == 0
    # the page says how to give the token, not only what the HTTP header should be
    assert "API token field" in page.inner_text("#request-status")
    assert "DATA_DIR/api-token" in page.inner_text("#request-status")
    # a token no HTTP header can carry is refused by the form, not by a TypeError from fetch
    page.fill("#token", "clé→😀")
    page.click("#token-form button")
    assert "not kept" in page.inner_text("#token-status")
    page.click(f"[data-service={SERVICE}] button.request")
    page.wait_for_function("document.querySelector('#request-status').textContent.includes('401')")
    assert "TypeError" not in page.inner_text("#request-status")


def test_declining_a_proposal(page, service):
    with CassiaClient(service.url) as c:
        proposed = [p.id for p in c.proposals() if p.status == "proposed"]
    assert proposed  # the seeded kitchen: a grocery box stands on the table
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.click(f"[data-proposal={proposed[0]}] button.decline")
    page.wait_for_selector(f"[data-proposal={proposed[0]}].declined")
    with CassiaClient(service.url) as c:
        assert {p.id: p.status for p in c.proposals()}[proposed[0]] == "declined"


def test_request_fills_the_gantt_live_and_moves_objects(page, service):
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.click(f"[data-service={SERVICE}] button.request")
    page.wait_for_selector("#gantt .bar")
    tasks = set(page.eval_on_selector_all("#gantt .bar", "ns => ns.map(n => n.dataset.task)"))
    assert len(tasks) == 14
    page.wait_for_selector("#request-status[data-final=succeeded]")
    done = set(page.eval_on_selector_all("#gantt .bar.done", "ns => ns.map(n => n.dataset.task)"))
    assert done == tasks
    # the proposals are asked again: the unpacked box proposes nothing any more
    with CassiaClient(service.url) as c:
        proposals = sorted(p.id for p in c.proposals())
    page.wait_for_function("ids => JSON.stringify([...document.querySelectorAll('#proposals li')]"
                           ".map(li => li.dataset.proposal).sort()) === JSON.stringify(ids)", arg=proposals)
    # the objects moved where their last task put them, as the knowledge base now says
    with CassiaClient(service.url) as c:
        state, objects = c.state(), c.objects.list()
    assert state.objects["sugar"].surface == "left_cupboard_lower"
    for o in objects:
        assert page.get_attribute(f"[data-kind=object][data-id={o.id}]", "data-surface") == \
            state.objects[o.id].surface
    assert_names_apart(page, service)  # the groceries in the cupboards and the fridge
    # Asked again, there would be nothing to do: the page says so, with Request off.
    offer = f"[data-service={SERVICE}]"
    page.wait_for_selector(f"{offer} .done")
    assert page.locator(f"{offer} button.request").is_disabled()
    shot(page, "web-page-executed.png")


def test_a_request_plans_only_what_is_left_to_do(page, service):
    """The groceries put away but the sugar, new in the box: only its tasks are planned, and
    the page says which tasks were skipped and why."""
    with CassiaClient(service.url, data_dir=service.data_dir) as c:
        tasks = c.recipes.get("unpack_groceries").tasks
        final = {t.object: t.surface for t in tasks if t.object}  # the last task's surface
        for obj, surface in final.items():
            where = "box" if obj == "sugar" else surface
            c.record_event({"entity": obj, "kind": "location", "value": where,
                            "relation": "inside" if where in ("box", "fridge") else "on"})
    page.reload()
    page.wait_for_selector("body[data-ready]")
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.click(f"[data-service={SERVICE}] button.request")
    page.wait_for_selector("#request-status[data-final=succeeded]")
    bars = set(page.eval_on_selector_all("#gantt .bar", "ns => ns.map(n => n.dataset.task)"))
    assert bars == {t.id for t in tasks if t.object == "sugar"}
    notes = page.inner_text("#request-notes")
    assert "skipped task 13: juice is already on fridge" in notes
    assert "sugar" not in notes
    with CassiaClient(service.url, data_dir=service.data_dir) as c:
        assert c.state().objects["sugar"].surface == final["sugar"]
        new_delivery(c)  # as the other tests expect to find the groceries


def test_sparql_box_shows_rows(page, service):
    page.fill("#sparql-query", "SELECT ?o ?m WHERE { ?o <http://cassia.dev/ont#mass> ?m }")
    page.click("#sparql-form button")
    page.wait_for_selector("table.results tbody tr")
    cells = page.eval_on_selector_all("table.results tbody tr",
                                      "rs => rs.map(r => [...r.cells].map(c => c.textContent))")
    with CassiaClient(service.url) as c:
        masses = {o.id: o.mass for o in c.objects.list() if o.mass is not None}
    assert {o.rpartition("#")[2]: float(m) for o, m in cells} == masses
    page.fill("#sparql-query", "SELEC oops")
    page.click("#sparql-form button")
    page.wait_for_function("document.querySelector('#sparql-status').textContent.includes('400')")
    # a graph query the page cannot tell by its first word (a comment, one line) is a graph too
    page.fill("#sparql-query", "# the masses\nPREFIX c: <http://cassia.dev/ont#> CONSTRUCT "
                               "{ ?o c:mass ?m } WHERE { ?o c:mass ?m }")
    page.click("#sparql-form button")
    page.wait_for_selector("#sparql-results pre")
    assert page.inner_text("#sparql-status") == "graph (Turtle)"
    assert "mass" in page.inner_text("#sparql-results pre")


def shot(page, name: str) -> None:
    """Keep a screenshot under artifacts/ and, for the README, under docs/images/."""
    out = ROOT / "artifacts" / name
    out.parent.mkdir(exist_ok=True)
    page.click("[data-kind=actor][data-id=CAPDI]")
    page.wait_for_selector("#details .caps")
    page.screenshot(path=str(out), full_page=True)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The README's copy is refreshed on request only, so a test run leaves the tree clean.
    readme_image = ROOT / "docs" / "images" / "web-page.png"
    if os.environ.get("CASSIA_UPDATE_DOCS_IMAGES") or not readme_image.exists():
        readme_image.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(out, readme_image)


def test_gantt_marks_handovers(page):
    # Table 4 (a): task 9 split between M1 and M2 by the suitability stage.
    schedule = {"makespan": 208.6, "assignments": [
        {"task": "8", "robot": "CAPDI", "start": 133.6, "finish": 178.6},
        {"task": "9", "robot": "M1", "start": 178.6, "finish": 193.0},
        {"task": "9", "robot": "M2", "start": 193.0, "finish": 208.6}]}
    drawn = page.evaluate("""async (schedule) => {
        const { Gantt } = await import("./web/gantt.js");
        const svg = document.querySelector("#gantt");
        const gantt = new Gantt(svg);
        gantt.draw(schedule);
        gantt.mark("9", "done");
        const bars = [...svg.querySelectorAll(".bar")];
        return { bars: bars.map(b => [b.dataset.task, b.dataset.robot, b.textContent,
                                      b.classList.contains("handover"),
                                      b.classList.contains("done")]),
                 links: svg.querySelectorAll(".handover-link").length,
                 rows: [...svg.querySelectorAll(".row-label")].map(t => t.textContent) };
    }""", schedule)
    assert drawn["rows"] == ["CAPDI", "M1", "M2"]
    assert sorted(drawn["bars"]) == [
        ["8", "CAPDI", "8task 8 · CAPDI · 133.6–178.6 s", False, False],
        ["9", "M1", "9 (1/2)task 9 · M1 · 178.6–193.0 s", True, True],
        ["9", "M2", "9 (2/2)task 9 · M2 · 193.0–208.6 s", True, True]]
    assert drawn["links"] == 1


def test_kitchen_and_controls_work_with_the_keyboard(page):
    # every kitchen element is a named button one can Tab to and open with Enter or Space
    names = page.eval_on_selector_all("#kitchen .clickable", "ns => ns.map(n => "
                                      "[n.getAttribute('tabindex'), n.getAttribute('role'), "
                                      "n.getAttribute('aria-label')])")
    assert names and all(t == "0" and r == "button" and label for t, r, label in names)
    assert page.get_by_role("button", name="actor CAPDI, available").count() == 1
    assert page.get_by_role("textbox", name="SPARQL query").count() == 1
    page.focus("#token")
    for _ in range(20):  # bounded: CAPDI is among the first elements after the header
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement.dataset.id") == "CAPDI":
            break
    assert page.evaluate("document.activeElement.dataset.id") == "CAPDI"
    page.keyboard.press("Enter")
    page.wait_for_selector("#details .caps")
    assert "actor CAPDI" in page.inner_text("#details")
    page.focus("[data-kind=surface][data-id=table]")
    page.keyboard.press(" ")
    page.wait_for_function("document.querySelector('#details h3').textContent === 'surface table'")


def test_failed_reads_are_shown_not_thrown(page):
    # open_page fails the test on an unhandled rejection; the page must show the problem
    problem = '{"title": "Internal Server Error", "status": 500, "detail": "boom", "errors": []}'
    page.route("**/composition", lambda r: r.fulfill(
        status=500, content_type="application/problem+json", body=problem))
    page.click(f"[data-service={SERVICE}] button.why")
    page.wait_for_function("document.querySelector('#details .error')?.textContent.includes('500: boom')")
    page.route("**/capabilities/*", lambda r: r.abort())
    page.click("[data-kind=actor][data-id=M1]")
    page.wait_for_function("document.querySelector('#details .error')?.textContent"
                           ".includes('could not be reached')")
    assert "actor M1" in page.inner_text("#details")


def test_narrow_viewport_does_not_scroll_sideways(browser, service):
    with open_page(browser, service.url, width=375, height=800) as page:
        page.fill("#sparql-query", "SELECT ?s ?p ?o WHERE { ?s ?p ?o } LIMIT 20")
        page.click("#sparql-form button")
        page.wait_for_selector("table.results tbody tr")
        widths = page.evaluate("[document.documentElement.scrollWidth, "
                               "document.documentElement.clientWidth]")
        assert widths[0] <= widths[1]  # the long IRIs scroll inside their panel
        for panel in page.query_selector_all("main > section"):
            box = panel.bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= 375
        page.screenshot(path=str(ROOT / "artifacts" / "web-page-375.png"), full_page=True)


def test_stream_replayed_after_a_reconnect_is_not_counted_twice(browser, service):
    """The service answers every event from the first also to a reconnecting EventSource:
    the page skips the ones it has seen (by id) and says the connection was lost meanwhile."""
    with CassiaClient(service.url, token=service.token) as c:
        new_delivery(c)  # an earlier test may have put the groceries away
    with open_page(browser, service.url) as page:
        first = []

        def cut(route):  # the first stream ends after three events: the browser reconnects
            if first:
                return route.continue_()
            text = route.fetch(timeout=60_000).text()  # the whole stream: it ends with the run
            sep = "\r\n\r\n" if "\r\n\r\n" in text else "\n\n"
            blocks = text.split(sep)
            finished = [i for i, b in enumerate(blocks) if "event: task_finished" in b]
            first.append(finished[1])  # the stream is cut after two finished tasks
            route.fulfill(status=200, headers={"content-type": "text/event-stream"},
                          body=sep.join(blocks[:finished[1] + 1]) + sep)

        page.route("**/executions/*/events", cut)
        page.fill("#token", service.token)
        page.click("#token-form button")
        page.click(f"[data-service={SERVICE}] button.request")
        page.wait_for_function("document.querySelector('#request-status').textContent"
                               ".includes('connection to the service lost, retrying… (2/14')")
        page.wait_for_selector("#request-status[data-final]")
        assert first
        assert page.inner_text("#request-status").endswith("succeeded: 14/14 tasks")


@pytest.fixture
def slow_service(tmp_path_factory):
    """A service of its own whose executions take about 30 s: time to reload, open a second
    tab, or kill it while one runs."""
    work = tmp_path_factory.mktemp("web-slow")
    svc = Service(seeded_copy(tmp_path_factory.getbasetemp(), work / "data"), work / "serve.log")
    svc.env["CASSIA_EXECUTION_TIME_SCALE"] = "5"
    svc.start()
    try:
        yield svc
    finally:
        svc.stop()


RUNNING_2 = "document.querySelector('#request-status').textContent.includes('running: 2/14')"


def request_until_two_tasks_ran(page, service) -> None:
    """Give the token, request the service, wait until its execution has finished 2 tasks."""
    page.fill("#token", service.token)
    page.click("#token-form button")
    page.click(f"[data-service={SERVICE}] button.request")
    page.wait_for_function(RUNNING_2)


def test_reload_and_second_tab_follow_the_running_execution(browser, slow_service):
    with open_page(browser, slow_service.url) as page:
        request_until_two_tasks_ran(page, slow_service)
        execution = page.inner_text("#request-status").split()[1]
        page.reload()
        page.wait_for_selector("body[data-ready=yes]")
        with open_page(browser, slow_service.url) as other:  # a second tab
            for p in (page, other):  # the state comes from the service, not from the tab
                p.wait_for_function(f"document.querySelector('#request-status').textContent"
                                    f".startsWith('execution {execution} running')")
                assert p.locator("#gantt .bar").count() == 14
            page.wait_for_selector("#request-status[data-final=succeeded]", timeout=120_000)
            other.wait_for_selector("#request-status[data-final=succeeded]", timeout=120_000)
            for p in (page, other):
                assert p.inner_text("#request-status").endswith("succeeded: 14/14 tasks")
                assert p.locator("#gantt .bar.done").count() == 14


def test_service_gone_mid_execution_is_reported(browser, slow_service):
    with open_page(browser, slow_service.url) as page:
        request_until_two_tasks_ran(page, slow_service)
        slow_service.kill()
        page.wait_for_function("document.querySelector('#request-status').textContent"
                               ".includes('connection to the service lost')", timeout=30_000)
        assert "error" in page.get_attribute("#request-status", "class").split()
        page.fill("#sparql-query", "ASK { ?s ?p ?o }")  # and a read now says why it fails
        page.click("#sparql-form button")
        page.wait_for_function("document.querySelector('#sparql-status').textContent"
                               ".includes('could not be reached')", timeout=30_000)


def test_stop_button_cancels_the_running_execution(browser, slow_service):
    with open_page(browser, slow_service.url) as page:
        assert page.locator("#cancel-execution").is_hidden()  # nothing runs yet
        request_until_two_tasks_ran(page, slow_service)
        execution = page.inner_text("#request-status").split()[1]
        # While it runs, the service is shown busy (a second request would be refused).
        offer = f"[data-service={SERVICE}]"
        page.wait_for_selector(f"{offer} .busy")
        assert page.locator(f"{offer} .busy").inner_text().startswith("offered, busy now: ")
        assert "moving " in page.locator(f"{offer} .busy").inner_text()
        assert page.locator(f"{offer} button.request").is_disabled()
        page.click("#cancel-execution")
        page.wait_for_selector("#request-status[data-final=cancelled]")
        page.wait_for_selector(f"{offer} button.request:enabled")  # free again
        assert page.locator(f"{offer} .busy").count() == 0
        assert page.inner_text("#request-status").startswith(f"execution {execution} cancelled")
        assert page.locator("#cancel-execution").is_hidden()
        with CassiaClient(slow_service.url) as c:
            view = c.execution(execution)
        assert view.status == "cancelled"
        states = {t: p.state for t, p in view.tasks.items()}
        assert list(states.values()).count("succeeded") >= 2
        stopped = {t for t, s in states.items() if s == "aborted"}
        # a task stopped mid-way shows as not done on the chart
        for task in stopped:
            assert "failed" in page.get_attribute(f"#gantt .bar[data-task='{task}']",
                                                  "class").split()


def test_why_a_task_failed_is_on_the_page(browser, slow_service):
    """The robot of the tasks still to come is taken offline while the execution runs: the
    page names each task that failed and why, next to the chart (it only marked the bars)."""
    with open_page(browser, slow_service.url) as page:
        request_until_two_tasks_ran(page, slow_service)
        execution = page.inner_text("#request-status").split()[1]
        with CassiaClient(slow_service.url, token=slow_service.token) as c:
            view = c.execution(execution)
            pending = sorted(t for t, p in view.tasks.items() if p.state == "pending")
            robot = view.tasks[pending[0]].robot
            c.record_event({"entity": robot, "kind": "availability", "value": False})
        page.wait_for_selector("#request-status[data-final=failed]", timeout=120_000)
        notes = page.inner_text("#request-notes")
        with CassiaClient(slow_service.url) as c:
            failed = {t: p.error for t, p in c.execution(execution).tasks.items()
                      if p.state == "failed"}
        assert failed and f"{robot} is offline" in failed.values()
        for task, why in failed.items():
            assert f"task {task} failed: {why}" in notes, notes
            assert "failed" in page.get_attribute(f"#gantt .bar[data-task='{task}']",
                                                  "class").split()
