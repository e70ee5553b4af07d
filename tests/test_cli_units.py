"""``cassia actors show ID``: one actor's facts, each quantity with its unit as the service's
ontology gives it ("payload  1.3 kg"), against a real service process."""
from __future__ import annotations

import json
import re

from clients.client import CassiaClient
from test_clients_cli import cli  # noqa: F401
from test_clients_support import service  # noqa: F401


def facts_of(out: str) -> dict[str, str]:
    lines = out.splitlines()
    assert lines[1].split() == ["fact", "value"]
    return dict(line.split(None, 1) for line in lines[3:])


def test_an_actors_quantities_show_their_units(cli, service):  # noqa: F811
    with CassiaClient(service.url) as c:
        arm = c.actors.get("M0")
    code, out, err = cli("actors", "show", "M0")
    assert code == 0, err
    assert out.splitlines()[0] == "actor M0"
    facts = facts_of(out)
    assert facts["payload"] == f"{arm.payload} kg"
    assert facts["gripper_opening"] == f"{arm.gripper_opening} m"
    assert facts["max_speed"] == f"{arm.max_speed} m/s"
    assert facts["max_wrist_torque"] == f"{arm.max_wrist_torque} N·m"
    assert facts["base"] == ", ".join(str(v) for v in arm.base) + " m"
    assert facts["type"] == arm.type and facts["available"] == "yes"


def test_json_is_the_record_with_its_numbers_bare(cli, service):  # noqa: F811
    code, out, _ = cli("actors", "show", "M0", "--json")
    with CassiaClient(service.url) as c:
        arm = c.actors.get("M0").model_dump(mode="json")
    assert code == 0 and json.loads(out) == {**arm, "available": True}


def test_an_unknown_actor_is_bad_input(cli):  # noqa: F811
    code, out, err = cli("actors", "show", "R2D2")
    assert code == 2 and out == "" and "No actor 'R2D2'" in err



def test_objects_lists_where_each_is_with_its_mass_and_size(cli, service):  # noqa: F811
    with CassiaClient(service.url) as c:
        milk, where = c.objects.get("milk"), c.state().objects["milk"]
    code, out, err = cli("objects")
    assert code == 0, err
    rows = [re.split(r"\s{2,}", line) for line in out.splitlines()]
    assert rows[0] == ["object", "type", "where", "mass (kg)", "size (m)"]
    assert [milk.id, milk.type, f"{where.relation} {where.surface}", str(milk.mass),
            f"{milk.width} x {milk.depth} x {milk.height}"] in rows


def test_an_objects_quantities_show_their_units(cli, service):  # noqa: F811
    with CassiaClient(service.url) as c:
        milk, where = c.objects.get("milk"), c.state().objects["milk"]
    code, out, err = cli("objects", "show", "milk")
    assert code == 0, err
    assert out.splitlines()[0] == "object milk"
    facts = facts_of(out)
    assert facts["mass"] == f"{milk.mass} kg" and facts["height"] == f"{milk.height} m"
    assert facts["where"] == f"{where.relation} {where.surface}"
    code, out, _ = cli("objects", "show", "milk", "--json")
    assert code == 0
    assert json.loads(out) == {**milk.model_dump(mode="json"),
                               "where": {"relation": where.relation, "surface": where.surface}}


def test_an_unknown_object_is_bad_input(cli):  # noqa: F811
    code, out, err = cli("objects", "show", "unicorn")
    assert code == 2 and out == "" and "No object 'unicorn'" in err
