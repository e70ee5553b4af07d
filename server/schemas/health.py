from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, Field


class Inference(BaseModel):
    """The inferred graph (``http://cassia.dev/graph/inferred``): is it up to date with the
    asserted facts, who built it, and how the automatic re-reasoning is doing."""

    fresh: bool = Field(description="Built from the current asserted facts (every write "
                                    "acknowledged so far). False after a write until the "
                                    "next reasoning run, or while the last run failed.")
    reasoner: str | None = Field(description="The reasoner that built it (hermit or owlrl).")
    reasoned_at: datetime | None = Field(description="When it was built (UTC).")
    revision: int = Field(description="Revision of the asserted facts; every write that "
                                      "changes the ontology or instances graph adds one.")
    inferred_revision: int = Field(description="The revision it was built from.")
    automatic: bool = Field(description="Whether the service re-reasons after writes "
                                        "(CASSIA_REASONING=auto).")
    pending: bool = Field(description="A reasoning run is scheduled or running.")
    runs: int = Field(description="Reasoning runs since the service started.")
    last_error: str | None = Field(description="Why the last run failed (e.g. the ontology "
                                               "is inconsistent); the last inferred graph is "
                                               "kept and served. None once a run succeeds.")


class Health(BaseModel):
    """What ``GET /health`` answers (the compose healthcheck reads ``status``)."""

    status: str = Field(description='"ok" while the knowledge base is open.')
    reasoner: str | None = Field(description="The OWL reasoner that ran on the knowledge base.")
    version: str
    inference: Inference | None = Field(
        None, description="State of the inferred graph (None: the knowledge base cannot tell).")
