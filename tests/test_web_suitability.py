"""The suitability viewer in a real browser (Debian's chromium via Playwright, like
``test_web_page.py``) and the Python client's suitability calls, against the service on a
loopback port over a copy of the seeded kitchen.

The service runs in this process (uvicorn in a thread) so that it sees this session's
``CASSIA_CACHE_DIR``: the reach maps are built into a temporary directory, not the user's."""
from __future__ import annotations

import base64
import os
import threading
import time
from pathlib import Path

import pytest

from clients.client import CassiaClient, CassiaError
from server.schemas.suitability import Building
from test_clients_support import free_port, seeded_copy
from test_web_page import CHROMIUM, browser, open_page  # noqa: F401  (the module's browser fixture)

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")
STARTUP_S = 60


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    import uvicorn

    from server.app import create_app
    from server.settings import Settings

    base = tmp_path_factory.getbasetemp()
    old = os.environ.get("CASSIA_CACHE_DIR")
    os.environ["CASSIA_CACHE_DIR"] = str(base / "suitability-reach-cache")
    data = seeded_copy(base, tmp_path_factory.mktemp("web-suitability") / "data")
    app = create_app(Settings(data_dir=data, device_adapters="", api_token="t-web-suit"))
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + STARTUP_S
    while not server.started and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    try:
        assert server.started, "the service did not start"
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        if old is None:
            os.environ.pop("CASSIA_CACHE_DIR", None)
        else:
            os.environ["CASSIA_CACHE_DIR"] = old


@pytest.fixture
def page(browser, url):  # noqa: F811
    with open_page(browser, url, height=1400) as page:
        yield page


def image_data(page) -> str:
    """The shown slice's pixels as a data URL (what the user sees, not the element's src)."""
    return page.eval_on_selector("#suit-image", """img => {
        const c = document.createElement("canvas");
        c.width = img.naturalWidth; c.height = img.naturalHeight;
        c.getContext("2d").drawImage(img, 0, 0);
        return c.toDataURL("image/png"); }""")


def test_viewer_builds_shows_a_slice_follows_the_slider_and_answers_a_click(page, url):
    assert page.locator("#suit-agent option").all_inner_texts() == ["CAPDI", "M0", "M1", "M2"]
    page.select_option("#suit-agent", "M1")
    page.click("#suit-build")  # no maps yet for this data directory: the viewer asks first
    page.wait_for_selector("#suit-image[data-ready=yes]:not([hidden])")
    size = page.eval_on_selector("#suit-image",
                                 "i => [i.naturalWidth, i.naturalHeight, i.clientWidth]")
    assert size[0] > 0 and size[1] > 0 and size[2] > 0
    z0 = float(page.get_attribute("#suit-image", "data-z"))
    assert z0 == pytest.approx(0.825)  # 0.80 m rounded to its voxel layer's centre
    before = image_data(page)
    page.eval_on_selector("#suit-z", """el => { el.value = "1.225";
        el.dispatchEvent(new Event("input", { bubbles: true })); }""")
    page.wait_for_function("document.querySelector('#suit-image').dataset.z === '1.225'")
    after = image_data(page)
    assert after != before  # another height, another slice
    assert base64.b64decode(after.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    with CassiaClient(url, timeout=90) as c:
        summary = c.suitability_summary("M1", wait=60)
        index = c.suitability()
    plot, grid = index.plot, index.grid
    assert "max" in page.inner_text("#suit-summary")
    assert f"{summary.reachable_voxels} reachable voxels" in page.inner_text("#suit-summary")
    # Click where M1's best voxel at this height is drawn; the table gives that voxel's values.
    page.eval_on_selector("#suit-z", f"""el => {{ el.value = "{summary.argmax[2]:.3f}";
        el.dispatchEvent(new Event("input", {{ bubbles: true }})); }}""")
    page.wait_for_function("document.querySelector('#suit-image').dataset.z === "
                           f"'{summary.argmax[2]:.3f}'")
    left, top, right, bottom = plot.box
    box = page.locator("#suit-image").bounding_box()
    scale = box["width"] / plot.width
    x, y = summary.argmax[0], summary.argmax[1]
    u = left + (x - grid.lower[0]) / (grid.upper[0] - grid.lower[0]) * (right - left)
    v = bottom - (y - grid.lower[1]) / (grid.upper[1] - grid.lower[1]) * (bottom - top)
    page.click("#suit-image", position={"x": u * scale, "y": v * scale})
    page.wait_for_selector("table.suit-point tr[data-agent=M1]")
    cells = page.eval_on_selector("table.suit-point tr[data-agent=M1]",
                                  "r => [...r.cells].map(c => c.textContent)")
    assert float(cells[1]) == pytest.approx(summary.max_phi, abs=5e-4)
    assert page.locator("table.suit-point tbody tr").count() == 4
    out = Path(__file__).resolve().parents[1] / "artifacts" / "web-suitability.png"
    out.parent.mkdir(exist_ok=True)
    page.locator("#suitability-panel").screenshot(path=str(out))  # kept by CI, for a look


def test_client_calls(url):
    with CassiaClient(url, timeout=90) as c:
        index = c.suitability()
        assert index.agents == ["CAPDI", "M0", "M1", "M2"]
        got = c.suitability_summary("CAPDI", object="sugar")  # a set not built yet: 202
        assert isinstance(got, Building) and got.object == "sugar"
        summary = c.suitability_summary("CAPDI", object="sugar", wait=60)
        assert summary.agent == "CAPDI" and summary.reachable_voxels > 0
        png = c.suitability_slice("CAPDI", 0.8, object="sugar")
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        sl = c.suitability_slice("CAPDI", 0.8, object="sugar", format="json")
        assert len(sl.phi) == index.grid.shape[0] and len(sl.phi[0]) == index.grid.shape[1]
        at = c.suitability_point(*summary.argmax, object="sugar")
        assert at.agents["CAPDI"].phi == pytest.approx(summary.max_phi)
        with pytest.raises(CassiaError) as err:
            c.suitability_point(0, 0, 3.0)
        assert err.value.status == 422 and ["query", "z"] in [e["loc"] for e in err.value.errors]
