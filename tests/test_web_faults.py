"""The web page where the other browser tests do not look (Debian's chromium via Playwright,
like ``test_web_page.py``, against a real ``cassia serve``): a crowded kitchen keeps every
object inside what holds it and on the map; every element of the map takes a mouse click; a
query answered late does not replace the answer to a later one; the pictures say what they
show; a long place id does not widen the details on a phone; a keyboard user can pass the
map's elements; text is readable (WCAG AA contrast); a page left open says when the service
is gone and recovers without a reload; reduced motion is honoured."""
from __future__ import annotations

from pathlib import Path

import pytest

import service_process
from clients.client import CassiaClient
from service_process import seeded_copy
from test_clients_support import Service
from test_web_audit import audited_page
from test_web_page import CHROMIUM, browser, service  # noqa: F401

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")

# Each shown object's square against what holds it: the surface's outline, the chip of the
# device it is in, the map; and whether a click on its centre reaches it.
PLACED = """() => {
    const box = (n) => n.getBoundingClientRect();
    const inside = (a, b) => b.left - 2 <= a.left && a.right <= b.right + 2 &&
                             b.top - 2 <= a.top && a.bottom <= b.bottom + 2;
    const map = box(document.querySelector("#kitchen"));
    const key = box(document.querySelector("#kitchen .key"));
    return [...document.querySelectorAll("#kitchen [data-kind=object]")]
      .filter((g) => g.style.display !== "none").map((g) => {
        const r = box(g.querySelector("rect"));
        const holder = document.querySelector(
          `#kitchen [data-id="${g.dataset.surface}"]:not([data-kind=object]) > rect`);
        const hit = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
        return { id: g.dataset.id, surface: g.dataset.surface, onMap: inside(r, map),
                 inHolder: holder ? inside(r, box(holder)) : null,
                 overKey: r.bottom > key.top && r.top < key.bottom,
                 clickable: hit?.closest(".clickable") === g };
      });
}"""


def test_a_crowded_kitchen_keeps_its_objects_where_they_are(browser, service):  # noqa: F811
    """Thirty objects in the box, eight in the cabinet (a chip below the map), four on a
    shelf with no place on the map: they used to run down the map over the table and the
    key, off the chip's left end and off the map's left edge."""
    added = {"box": [f"crate_{i}" for i in range(24)],
             "cabinet": [f"jar_{i}" for i in range(8)],
             "windowsill": [f"plant_{i}" for i in range(4)]}
    with CassiaClient(service.url, token=service.token) as c:
        c.surfaces.create({"id": "windowsill", "type": "Shelf"})  # no position
        for surface, objects in added.items():
            for obj in objects:
                c.objects.create({"id": obj, "type": "GroceryItem"})
                c.record_event({"entity": obj, "kind": "location", "value": surface,
                                "relation": "inside" if surface != "windowsill" else "on"})
    try:
        with audited_page(browser, service.url) as page:
            page.wait_for_function("document.getAnimations().every((a) => a.playState !== 'running')")
            placed = {p["id"]: p for p in page.evaluate(PLACED)}
            for surface, objects in added.items():
                for obj in objects:
                    p = placed[obj]
                    assert p["surface"] == surface
                    assert p["onMap"] and not p["overKey"], p
                    assert p["inHolder"] is not False, p  # inside the box's outline, the chip
                    assert p["clickable"], p
            in_box = [p for p in placed.values() if p["surface"] == "box"]
            assert len(in_box) >= 30 and all(p["inHolder"] for p in in_box)
            page.click("[data-kind=object][data-id=crate_23]")  # the mouse reaches them
            page.wait_for_function("document.querySelector('#details h3')?.textContent === "
                                   "'object crate_23'")
    finally:
        with CassiaClient(service.url, token=service.token) as c:
            for obj in sum(added.values(), []):
                c.objects.delete(obj)
            c.surfaces.delete("windowsill")


# Kitchen elements no point of which a click reaches (sampled on a 21 x 21 grid of each).
UNREACHABLE = """() => [...document.querySelectorAll("#kitchen .clickable")].filter((g) => {
    const r = g.getBoundingClientRect();
    for (let i = 0; i <= 20; i++) for (let j = 0; j <= 20; j++) {
      const hit = document.elementFromPoint(r.left + r.width * i / 20, r.top + r.height * j / 20);
      if (hit?.closest(".clickable") === g) return false;
    }
    return true;
  }).map((g) => `${g.dataset.kind}:${g.dataset.id}`)"""


def test_every_element_of_the_map_can_be_clicked(browser, service):  # noqa: F811
    """A cupboard is covered by its shelves, a place by the robot standing on it or the
    groceries on it: their names open them (they did not take a click)."""
    with audited_page(browser, service.url) as page:
        # The fridge is drawn over its one shelf, which the keyboard reaches (Tab, Enter).
        assert set(page.evaluate(UNREACHABLE)) <= {"surface:fridge_shelf"}
        for surface in ("left_cupboard", "right_cupboard", "capdi_home"):
            page.click(f"[data-kind=surface][data-id={surface}] text", timeout=5_000)
            page.wait_for_function("s => document.querySelector('#details h3')?.textContent "
                                   "=== `surface ${s}`", arg=surface)


def test_a_query_answered_late_does_not_replace_a_later_one(browser, service):  # noqa: F811
    with audited_page(browser, service.url) as page:
        held = []
        page.route("**/sparql", lambda route: held.append(route) if not held
                   else route.continue_())
        page.fill("#sparql-query", "SELECT ?o WHERE { ?o <http://cassia.dev/ont#mass> ?m }")
        page.click("#sparql-form button")
        for _ in range(100):  # bounded: the first query is held back by the route
            if held:
                break
            page.wait_for_timeout(50)
        page.fill("#sparql-query", "ASK { ?s ?p ?o }")
        page.click("#sparql-form button")
        page.wait_for_selector("#sparql-results p.boolean")
        with page.expect_response("**/sparql"):
            held[0].continue_()  # the first query's answer comes after the second's
        page.wait_for_load_state("networkidle")
        page.evaluate("new Promise((done) => setTimeout(done, 300))")  # its handler has run
        assert page.inner_text("#sparql-results") == "yes"
        assert page.locator("#sparql-results table").count() == 0
        assert page.inner_text("#sparql-status") == ""


def test_the_pictures_say_what_they_show(browser, service):  # noqa: F811
    """The Gantt chart (one image to a screen reader) and the Φ slice were "Gantt chart" and
    "Φ slice" whatever they showed."""
    with audited_page(browser, service.url) as page:
        label = page.evaluate("""async () => {
            const { Gantt } = await import("./web/gantt.js");
            const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
            new Gantt(svg).draw({ makespan: 208.6, assignments: [
              { task: "8", robot: "CAPDI", start: 133.6, finish: 178.6 },
              { task: "9", robot: "M1", start: 178.6, finish: 193.0 },
              { task: "9", robot: "M2", start: 193.0, finish: 208.6 }] });
            return svg.getAttribute("aria-label");
        }""")
        assert label == "Gantt chart: 2 tasks on CAPDI, M1, M2, makespan 208.6 s"
        # The slice as the service would answer it, without building the maps here.
        png = page.screenshot(clip={"x": 0, "y": 0, "width": 8, "height": 8})
        page.route("**/suitability/M1/slice?*", lambda r: r.fulfill(
            status=200, body=png, headers={"content-type": "image/png", "X-Slice-Z": "0.825"}))
        page.route("**/suitability/M1?*", lambda r: r.fulfill(
            status=202, json={"status": "building", "object": "pasta"}))
        page.select_option("#suit-agent", "M1")
        page.click("#suit-build")
        page.wait_for_selector("#suit-image:not([hidden])")
        assert page.get_attribute("#suit-image", "alt") == \
            "Φ of M1 carrying pasta, slice at z = 0.825 m"


def test_a_long_place_name_does_not_widen_the_details_on_a_phone(browser, service):  # noqa: F811
    """The move form's list of places was as wide as the longest place's id: on a phone the
    details panel scrolled sideways to reach it."""
    long_id = "a_very_long_surface_identifier_" + "z" * 160
    with CassiaClient(service.url, token=service.token) as c:
        c.surfaces.create({"id": long_id, "type": "Shelf"})
    try:
        with audited_page(browser, service.url, width=375, height=667) as page:
            page.focus("[data-kind=object][data-id=pasta]")
            page.keyboard.press("Enter")
            page.wait_for_selector("#move-to")
            assert long_id in page.eval_on_selector_all("#move-to option", "os => os.map(o => o.value)")
            assert page.evaluate("[...document.querySelectorAll('#details, #move-object')]"
                                 ".every((n) => n.scrollWidth <= n.clientWidth)")
            panel, select = (page.locator(s).bounding_box() for s in ("#details", "#move-to"))
            assert select["x"] + select["width"] <= panel["x"] + panel["width"]
    finally:
        with CassiaClient(service.url, token=service.token) as c:
            c.surfaces.delete(long_id)


def test_a_keyboard_user_can_pass_the_maps_elements(browser, service):  # noqa: F811
    """Each element of the map is a Tab stop (about forty in the seeded kitchen, hundreds in
    a full one): a link, shown when focused, goes past them to the services."""
    with audited_page(browser, service.url) as page:
        stops = page.locator("#kitchen [tabindex='0']").count()
        page.focus("#token")
        for _ in range(6):  # bounded: the link follows the header's four controls
            page.keyboard.press("Tab")
            if page.evaluate("document.activeElement.classList.contains('skip')"):
                break
        link = page.locator("a.skip")
        assert page.evaluate("document.activeElement === document.querySelector('a.skip')")
        box = link.bounding_box()
        assert box and box["width"] > 0 and box["x"] >= 0  # in sight while it has the focus
        page.keyboard.press("Enter")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.closest('#services') !== null")
        assert page.evaluate("document.activeElement.textContent") == "Request"
        assert stops > 30  # what it passed


# Text whose contrast with what is behind it is under WCAG's AA minimum (4.5:1; 3:1 for
# large text): [tag, text, ratio]. Behind a HTML text is the nearest opaque background, behind
# an SVG text the shape under its centre painted before it (so the page must be tall enough to
# show it all; a shape painted over a text, an object on a place's name, hides it, and was
# taken for its background when the groceries stood on the box's names).
LOW_CONTRAST = """() => {
  const rgb = (s) => (s.match(/[\\d.]+/g) || []).map(Number);
  const solid = (c) => c.length === 3 || (c.length === 4 && c[3] > 0.5);
  const lum = (c) => c.slice(0, 3).map((v) => (v /= 255) <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4)
    .reduce((a, v, i) => a + v * [0.2126, 0.7152, 0.0722][i], 0);
  const ratio = (a, b) => { const [x, y] = [lum(a), lum(b)]; return (Math.max(x, y) + 0.05) / (Math.min(x, y) + 0.05); };
  const behind = (el) => {
    if (el instanceof SVGElement) {
      const r = el.getBoundingClientRect();
      const shape = document.elementsFromPoint(r.left + r.width / 2, r.top + r.height / 2).find((n) =>
        n instanceof SVGGeometryElement && !(n instanceof SVGTextElement) &&
        (n.compareDocumentPosition(el) & Node.DOCUMENT_POSITION_FOLLOWING) &&
        solid(rgb(getComputedStyle(n).fill)) && +getComputedStyle(n).fillOpacity > 0.5);
      return shape ? rgb(getComputedStyle(shape).fill) : [255, 255, 255];
    }
    for (let n = el; n; n = n.parentElement) {
      const c = rgb(getComputedStyle(n).backgroundColor);
      if (solid(c)) return c;
    }
    return [255, 255, 255];
  };
  const low = [], walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let t; (t = walker.nextNode());) {
    const el = t.parentElement, style = getComputedStyle(el);
    if (!t.textContent.trim() || !el.getBoundingClientRect().width || style.display === "none") continue;
    const c = ratio(rgb(el instanceof SVGElement ? style.fill : style.color), behind(el));
    const size = parseFloat(style.fontSize), large = size >= 24 || (+style.fontWeight >= 700 && size >= 18.66);
    if (c < (large ? 3 : 4.5)) low.push([el.tagName, t.textContent.trim().slice(0, 30), +c.toFixed(2)]);
  }
  return low;
}"""


def test_text_is_readable_against_what_is_behind_it(browser, service):  # noqa: F811
    """Hints, states and the Gantt's axis (#777 on white: 4.48:1), errors (#c8553d: 4.35:1),
    robots' and devices' names (white on #3a9d5d: 3.41:1) and the box's names (3.25:1) were
    under WCAG AA's 4.5:1."""
    with audited_page(browser, service.url, height=2400) as page:
        page.click("[data-kind=actor][data-id=M2]")
        page.click("#toggle-availability")  # no token: refused, an error line
        page.wait_for_selector("#details .error")
        page.evaluate("""async () => {
            const { Gantt } = await import("./web/gantt.js");
            const gantt = new Gantt(document.querySelector("#gantt"));
            gantt.draw({ makespan: 90, assignments: ["done", "failed", "running", "planned"].map(
              (task, i) => ({ task, robot: `M${i}`, start: 10 * i, finish: 10 * i + 40 })) });
            for (const state of ["done", "failed", "running"]) gantt.mark(state, state);
        }""")
        assert page.evaluate(LOW_CONTRAST) == []
        # what was measured: the names on the robots, the error, the bars' names
        assert page.locator("#kitchen .robot text").count() == 4
        assert page.locator("#gantt .bar text").count() == 4


@pytest.fixture
def own_service(tmp_path_factory):
    """A service of its own, to kill and start again."""
    work = tmp_path_factory.mktemp("web-faults")
    svc = Service(seeded_copy(tmp_path_factory.getbasetemp(), work / "data"), work / "serve.log")
    svc.start()
    try:
        yield svc
    finally:
        svc.stop()


def test_a_page_left_open_says_the_service_is_gone_and_recovers(browser, own_service,  # noqa: F811
                                                                 monkeypatch):
    """Killed and started again while the page was open and idle: the page said nothing,
    and went on showing what it had read before."""
    with audited_page(browser, own_service.url) as page:
        assert page.locator("#connection").is_hidden()
        with CassiaClient(own_service.url, token=own_service.token) as c:  # the page is stale
            c.record_event({"entity": "pasta", "kind": "location", "value": "table",
                            "relation": "on"})
        port = int(own_service.url.rsplit(":", 1)[1])
        own_service.kill()
        page.wait_for_selector("#connection:not([hidden])", timeout=20_000)
        assert "not answering" in page.inner_text("#connection")
        assert page.get_attribute("#connection", "role") == "status"  # read out
        monkeypatch.setattr(service_process, "free_port", lambda: port)  # the same address
        own_service.start()
        page.wait_for_selector("#connection", state="hidden", timeout=30_000)
        page.wait_for_function("document.querySelector('[data-kind=object][data-id=pasta]')"
                               ".dataset.surface === 'table'")  # what is true now, no reload


def test_a_page_that_could_not_load_its_data_loads_it_once_the_service_answers(
        browser, service):  # noqa: F811
    """The service stopped answering between the page and its data: the page said so and
    stayed empty until reloaded by hand."""
    context = browser.new_context(viewport={"width": 1280, "height": 1100})
    page = context.new_page()
    page.set_default_timeout(60_000)
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        for path in ("**/state", "**/health"):
            page.route(path, lambda route: route.abort())
        page.goto(service.url + "/")
        page.wait_for_selector("body[data-ready=error]")
        assert "could not be reached" in page.inner_text("#request-status")
        page.wait_for_selector("#connection:not([hidden])", timeout=20_000)
        page.unroute("**/state")
        page.unroute("**/health")  # the service answers again
        page.wait_for_selector("body[data-ready=yes]", timeout=30_000)
        assert page.locator("#connection").is_hidden()
        assert page.locator("[data-kind=object][data-id=pasta]").count() == 1
        assert "error" not in (page.get_attribute("#request-status", "class") or "").split()
    finally:
        context.close()
    assert errors == []


def test_objects_jump_for_a_user_who_asks_for_less_motion(browser, service):  # noqa: F811
    """The objects glide to where a task put them; with the system's reduced motion setting
    they glided all the same."""
    with audited_page(browser, service.url) as page:
        move = ("async (s) => { const { kitchen } = await import('./web/details.js'); "
                "kitchen.moveObject('pasta', s); return document.getAnimations().length; }")
        assert page.evaluate(move, "table") > 0  # what is checked: the move is animated
        page.emulate_media(reduced_motion="reduce")
        assert page.evaluate(move, "left_cupboard_lower") == 0
        assert page.get_attribute("[data-kind=object][data-id=pasta]", "data-surface") == \
            "left_cupboard_lower"
