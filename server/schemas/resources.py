"""Request and response bodies of the knowledge-base resources (actors, capabilities, objects,
surfaces, devices, skills, recipes). They mirror the fields of ``ontology.crud.KINDS`` but are
the HTTP contract: unknown fields are refused (422 naming the field), lengths checked here.

For each kind: ``<Kind>Create`` (POST body, with ``id``), ``<Kind>Update`` (PATCH body, every
field optional, only the fields sent change) and ``<Kind>`` (what GET answers).
"""
from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt

Id = str
# Strict scalars: lax pydantic would take `false` for 0.0 and `0` for false, which the schema
# (number, boolean) refuses; a JSON integer is still a number. NaN and ±Infinity (which Python's
# json accepts) are refused too: SQLite would store NaN as NULL and JSON cannot answer either.
Number = Annotated[StrictFloat, AllowInfNan(False)]
Vec3 = tuple[Number, Number, Number]
ID_FIELD = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.\-]*$", max_length=200,
                 description="Letters, digits, '_', '.', '-'; starts with a letter or '_'.")


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---- actors and devices (the same fields: a device is an actor of the environment) ----
class _ActorFields(_Body):
    type: str | None = Field(None, description="Class, e.g. MobileManipulator (default Actor).")
    label: str | None = None
    capabilities: list[str] | None = Field(None, description="Capability classes it has.")
    reaches: list[Id] | None = Field(None, description="Places it can reach.")
    payload: Number | None = Field(None, ge=0, description="kg")
    gripper_opening: Number | None = Field(None, ge=0, description="m")
    reach: Number | None = Field(None, ge=0, description="m")
    max_speed: Number | None = Field(None, ge=0, description="m/s")
    max_wrist_torque: Number | None = Field(None, ge=0, description="N·m")
    base: Vec3 | None = Field(None, description="Base position x, y, z (m).")
    has_door: StrictBool | None = None
    location: Id | None = None


class ActorCreate(_ActorFields):
    id: Id = ID_FIELD


class ActorUpdate(_ActorFields):
    pass


class Actor(ActorCreate):
    model_config = ConfigDict(extra="ignore")


DeviceCreate, DeviceUpdate, Device = ActorCreate, ActorUpdate, Actor


# ---- capabilities (classes of the hierarchy rooted at Information and Operation) ----
class CapabilityUpdate(_Body):
    label: str | None = None
    parents: list[str] | None = Field(None, min_length=1,
                                      description="Parent capabilities, e.g. ['Operation'].")


class CapabilityCreate(CapabilityUpdate):
    id: Id = ID_FIELD
    parents: list[str] = Field(min_length=1, description="Parent capabilities.")


class Capability(CapabilityCreate):
    model_config = ConfigDict(extra="ignore")
    parents: list[str] = []
    ancestors: list[str] = Field([], description="Everything it implies, itself included.")


# ---- objects ----
class _ObjectFields(_Body):
    type: str | None = Field(None, description="Class, e.g. GroceryItem (default Item).")
    label: str | None = None
    mass: Number | None = Field(None, ge=0, description="kg")
    width: Number | None = Field(None, ge=0, description="m")
    depth: Number | None = Field(None, ge=0, description="m")
    height: Number | None = Field(None, ge=0, description="m")


class ObjectCreate(_ObjectFields):
    id: Id = ID_FIELD


class ObjectUpdate(_ObjectFields):
    pass


class Object(ObjectCreate):
    model_config = ConfigDict(extra="ignore")


# ---- surfaces (places) ----
class _SurfaceFields(_Body):
    type: str | None = Field(None, description="Class, e.g. Table (default Place).")
    label: str | None = None
    position: Vec3 | None = None
    extent: Vec3 | None = None
    part_of: Id | None = None


class SurfaceCreate(_SurfaceFields):
    id: Id = ID_FIELD


class SurfaceUpdate(_SurfaceFields):
    pass


class Surface(SurfaceCreate):
    model_config = ConfigDict(extra="ignore")


# ---- skills ----
class _SkillFields(_Body):
    type: str | None = None
    label: str | None = None
    capability: str | None = Field(None, description="The capability the skill realises.")
    performer: Id | None = Field(None, description="The actor that has the skill.")


class SkillCreate(_SkillFields):
    id: Id = ID_FIELD


class SkillUpdate(_SkillFields):
    pass


class Skill(SkillCreate):
    model_config = ConfigDict(extra="ignore")


# ---- recipes ----
class RecipeTask(_Body):
    id: str = Field(max_length=100)
    capability: str
    action: str | None = None
    object: Id | None = None
    surface: Id | None = None
    location: Id | None = None
    duration: Number | None = Field(None, ge=0, description="s")
    type: StrictInt | None = Field(None, description="Task type code (paper Table 3).")
    predecessors: list[str] = []


class _RecipeFields(_Body):
    type: str | None = None
    label: str | None = None
    realizes: Id | None = Field(None, description="The service the recipe provides.")
    tasks: list[RecipeTask] | None = None


class RecipeCreate(_RecipeFields):
    id: Id = ID_FIELD


class RecipeUpdate(_RecipeFields):
    pass


class Recipe(RecipeCreate):
    model_config = ConfigDict(extra="ignore")
