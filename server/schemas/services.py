from __future__ import annotations

from pydantic import BaseModel, Field


class ServiceOffer(BaseModel):
    """One recipe's offer under the actors available now (paper §3: a service is offered when
    every task of its recipe has a capable, available actor)."""

    recipe: str
    possible: bool
    missing: list[str] = Field(description=(
        "A capability no available actor has ('Cap'), or one whose available holders all "
        "fail to reach the task's location ('Cap at location')."))
    actors: dict[str, list[str]] = Field(description="Task index -> capable available actors.")
    busy: dict[str, str] = Field(default_factory=dict, description=(
        "Capable available actor -> why it cannot take this service now ('busy in "
        "execution X': a running execution still needs it)."))
    in_use: dict[str, str] = Field(default_factory=dict, description=(
        "Object the recipe moves -> the running execution that has still to move it."))
    done: bool = Field(False, description=(
        "Every object the recipe moves is already where it would leave it (a request now "
        "is refused: nothing to do)."))
    ready: bool = Field(description=(
        "A request now would be planned rather than refused as busy or as done: possible, "
        "every task has a capable actor that is not busy, no object it moves is in use, and "
        "it has work left."))


class ServiceRequestCreate(BaseModel):
    """Options of a service request; all optional."""

    model_config = {"extra": "forbid"}

    method: str | None = Field(None, description="Planner method (default: the planner's).")
    bid_rule: str | None = Field(None, description="Auction bid rule (default: the planner's).")
    environment: str | None = Field(None, description="Only actors of this environment.")


class ServiceRequest(BaseModel):
    """A request for a service: the recipe chosen, the planning problem built from the
    knowledge base, and the schedule the auction found."""

    id: str
    service: str
    recipe: str
    status: str = Field(description='"executing" while its execution runs, then the '
                                    "execution's final status (succeeded, failed, cancelled, "
                                    "interrupted).")
    execution: str = Field(description="The execution's id (see /executions/{id}).")
    excluded: dict[str, str] = Field(description="Actors able to help but left out, and why.")
    skipped: dict[str, str] = Field(default_factory=dict, description=(
        "Recipe tasks left out of the problem because their object is already where the "
        "recipe would leave it: task -> why ('sugar is already on left_cupboard_lower')."))
    problem: dict = Field(description="The planner problem (its JSON format).")
    proposal: str | None = Field(None, description=(
        "The proactive offer whose acceptance made this request (see /services/proposals), "
        "if any."))
    schedule: dict = Field(description="The planner's schedule (with its STN).")


class Proposal(BaseModel):
    """A service the context suggests (a proactive offer)."""

    id: str = Field(description="The context rule that raised it.")
    service: str
    reason: str
    status: str = Field(description="proposed, accepted or declined.")


class Candidate(BaseModel):
    actor: str
    factor: float = Field(ge=0, le=1, description="Competence under the current context.")
    kind: str = Field(description="manipulation, interaction or perception (paper §3).")
    terms: dict = Field(description="The evaluation's parameters (e.g. p1, p4, reach).")
    why: str


class ComposedTask(BaseModel):
    task: str
    capability: str
    chosen: str | None = Field(description="The most competent candidate (None: nobody can).")
    candidates: list[Candidate] = Field(description="Every capable actor, most competent first.")


class Composition(BaseModel):
    """A service composed of skills: for each task of its recipe, the candidates ranked by
    competence and the one chosen."""

    service: str
    recipe: str
    possible: bool
    tasks: list[ComposedTask]
