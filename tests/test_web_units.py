"""The web page's details show each quantity with its unit, as the ontology gives it
(``qudt:hasUnit`` and the unit's ``qudt:symbol``, ontology/cassia.ttl): "payload 1.5 kg", a
base pose "… m". Debian's chromium via Playwright against a real ``cassia serve``, like
``test_web_page.py``."""
from __future__ import annotations

from pathlib import Path

import pytest

from clients.client import CassiaClient
from test_web_page import CHROMIUM, browser, open_page, service  # noqa: F401

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")
FACTS = """() => Object.fromEntries([...document.querySelectorAll('#details dl dt')]
    .map((dt) => [dt.textContent, dt.nextElementSibling.textContent]))"""


def js_number(value: float) -> str:
    """``String(value)`` in JavaScript, for the seed's plain decimals."""
    return str(int(value)) if value == int(value) else repr(value)


def details_of(page, selector: str, heading: str) -> dict[str, str]:
    page.click(selector)
    page.wait_for_function("(h) => document.querySelector('#details h3')?.textContent === h",
                           arg=heading)
    return page.evaluate(FACTS)


def test_an_actors_quantities_show_their_units(browser, service):  # noqa: F811
    with CassiaClient(service.url) as c:
        arm = c.actors.get("M0")
    assert None not in (arm.payload, arm.gripper_opening, arm.max_speed,
                        arm.max_wrist_torque, arm.base)
    with open_page(browser, service.url) as page:
        facts = details_of(page, "[data-kind=actor][data-id=M0]", "actor M0")
    assert facts["payload"] == f"{js_number(arm.payload)} kg"
    assert facts["gripper_opening"] == f"{js_number(arm.gripper_opening)} m"
    assert facts["max_speed"] == f"{js_number(arm.max_speed)} m/s"
    assert facts["base"] == ", ".join(js_number(v) for v in arm.base) + " m"
    assert facts["max_wrist_torque"] == f"{js_number(arm.max_wrist_torque)} N·m"
    assert facts["type"] == arm.type  # words get no unit


def test_an_objects_mass_and_size_show_their_units(browser, service):  # noqa: F811
    with CassiaClient(service.url) as c:
        milk = c.objects.get("milk")
    with open_page(browser, service.url) as page:
        facts = details_of(page, "[data-kind=object][data-id=milk]", "object milk")
    assert facts["mass"] == f"{js_number(milk.mass)} kg"
    assert facts["width"] == f"{js_number(milk.width)} m"


def test_the_units_are_the_ontologys_not_the_pages(browser, service):  # noqa: F811
    """A unit the store's ontology changes is the one the page shows; a property left with
    two units has no clear one and shows its number bare."""
    cassia, unit, qudt = ("http://cassia.dev/ont#", "http://qudt.org/vocab/unit/",
                          "http://qudt.org/schema/qudt/")
    with CassiaClient(service.url, token=service.token) as c:
        arm, milk = c.actors.get("M0"), c.objects.get("milk")
        c.sparql_update(f"""
            DELETE DATA {{ GRAPH <http://cassia.dev/graph/ontology> {{
                <{cassia}payload> <{qudt}hasUnit> <{unit}KiloGM> }} }} ;
            INSERT DATA {{ GRAPH <http://cassia.dev/graph/ontology> {{
                <{cassia}payload> <{qudt}hasUnit> <{unit}GM> .
                <{unit}GM> <{qudt}symbol> "g" .
                <{cassia}mass> <{qudt}hasUnit> <{unit}GM> }} }}""")
    try:
        with open_page(browser, service.url) as page:
            facts = details_of(page, "[data-kind=actor][data-id=M0]", "actor M0")
            assert facts["payload"] == f"{js_number(arm.payload)} g"
            facts = details_of(page, "[data-kind=object][data-id=milk]", "object milk")
            assert facts["mass"] == js_number(milk.mass)  # kg and g: no clear unit
    finally:
        with CassiaClient(service.url, token=service.token) as c:
            c.sparql_update(f"""
                DELETE DATA {{ GRAPH <http://cassia.dev/graph/ontology> {{
                    <{cassia}payload> <{qudt}hasUnit> <{unit}GM> .
                    <{unit}GM> <{qudt}symbol> "g" .
                    <{cassia}mass> <{qudt}hasUnit> <{unit}GM> }} }} ;
                INSERT DATA {{ GRAPH <http://cassia.dev/graph/ontology> {{
                    <{cassia}payload> <{qudt}hasUnit> <{unit}KiloGM> }} }}""")
