from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool


def _not_a_number(value: object) -> object:
    """Refuse a bare number: lax pydantic reads ``0.5`` as Unix seconds, which the schema
    (an ISO 8601 date-time string) does not allow and no client means."""
    if isinstance(value, (int, float)):
        raise ValueError("must be an ISO 8601 date-time string, not a number")
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return value
        raise ValueError("must be an ISO 8601 date-time, e.g. 2024-05-01T12:00:00Z, "
                         "not a number")
    return value


# An ISO 8601 time: in a body (StateEventCreate.at) and in ``?at=``.
IsoTime = Annotated[datetime, BeforeValidator(_not_a_number)]


class ObjectPlace(BaseModel):
    relation: Literal["on", "inside"]
    surface: str


class State(BaseModel):
    """The environment state at ``time``."""

    time: datetime
    objects: dict[str, ObjectPlace] = Field(description="Where each object is.")
    doors: dict[str, str] = Field(description="open / closed per device with a door.")
    devices: dict[str, str] = Field(description="Free-text state per device (on, off...).")
    actors: dict[str, bool] = Field(description="Availability per actor.")


class StateEventCreate(BaseModel):
    """One change of the environment: an object moved, a door opened, an actor unavailable."""

    model_config = ConfigDict(extra="forbid")

    entity: str = Field(description="The object, device or actor that changed.")
    kind: Literal["location", "door", "device", "availability"]
    value: str | StrictBool = Field(description="location: a surface id; door: open/closed; "
                                          "device: its state; availability: true/false.")
    relation: Literal["on", "inside"] | None = Field(
        None, description="For a location: on the place or inside it; by default inside a "
                          "Container (the box, a cupboard, the fridge), on anything else.")
    at: IsoTime | None = Field(None, description="When (default now); with a time zone.")


class StateEvent(BaseModel):
    model_config = ConfigDict(extra="ignore")

    event: str
    entity: str
    kind: str
    value: str | bool
    relation: str | None = None
    time: datetime
