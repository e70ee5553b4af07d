"""Service settings, read from ``CASSIA_*`` environment variables (pydantic-settings)."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Everything the service needs to start; each field can be set as ``CASSIA_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="CASSIA_", extra="ignore")

    data_dir: Path = Field(Path("./data"), description="Where the knowledge base lives.")
    api_token: SecretStr | None = Field(
        None, description="Bearer token for writes; generated into DATA_DIR/api-token if unset.")
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    sparql_timeout_s: float = Field(10.0, gt=0, description="Time limit of one SPARQL request.")
    max_body_bytes: int = Field(4 * 1024 * 1024, gt=0, description="Larger bodies get 413.")
    # rdflib's SPARQL parser is slow (~15-65 µs per character) and runs under one process-wide
    # lock that no time limit can interrupt: a 4 MB query would stall every other query for
    # minutes. 128 Ki characters parse in well under the default time limit.
    sparql_max_chars: int = Field(128 * 1024, gt=0,
                                  description="Longer SPARQL queries and updates get 413.")
    # INSERT DATA / DELETE DATA (bulk loads: rdflib's SPARQLUpdateStore.addN, SPARQLWrapper)
    # have a linear parser of their own (~35 µs per triple), outside the parse lock: they may
    # be this long. The body still has to fit max_body_bytes (a form-encoded update grows by
    # its percent-escapes), and applying them still has to fit sparql_timeout_s.
    sparql_data_max_chars: int = Field(
        16 * 1024 * 1024, gt=0,
        description="Longer INSERT DATA / DELETE DATA updates get 413 (also bounded by "
                    "max_body_bytes); other updates and queries keep sparql_max_chars.")
    # Writes make the inferred graph stale; with "auto" the service rebuilds it in the
    # background (debounced) and reads that see it wait for the rebuild (read-your-writes).
    reasoning: Literal["auto", "off"] = Field(
        "auto", description="auto: re-reason after writes of static facts, and let reads that "
                            "see the inferred graph wait for it; off: reason only when the "
                            "knowledge base is first seeded.")
    reasoning_delay_s: float = Field(
        0.5, ge=0, description="Quiet time after the last write before re-reasoning, so a "
                               "burst of writes costs one run (a read starts it at once).")
    reasoning_max_delay_s: float = Field(
        10.0, ge=0, description="Longest a write waits for its run while writes keep coming.")
    reasoning_wait_s: float = Field(
        60.0, ge=0, description="Longest a read waits for the inferred graph to be rebuilt "
                                "before answering on the last one.")
    execution_time_scale: float = Field(
        1.0, gt=0, description="Simulated seconds per wall second when executing schedules.")
    executor: Literal["auto", "replay", "pybullet"] = Field(
        "auto", description="pybullet: run the schedule in the simulated kitchen (with "
                            "suitability handovers); replay: follow it without physics; auto: "
                            "pybullet when the kitchen can simulate the problem, else replay.")
    simulator_scenario: str = Field("kitchen-sim1", description="Kitchen the simulator builds.")
    # Read by server.devices.build_registry: a comma list of adapters ("simulated", "mqtt");
    # None = its default, "" = no device adapters. Its other settings come from CASSIA_DEVICE_*
    # and CASSIA_MQTT_* (see server.devices).
    device_adapters: str | None = None
    # CORS is off unless origins are listed (e.g. CASSIA_CORS_ORIGINS='["http://localhost:3000"]').
    cors_origins: list[str] = Field(default_factory=list)
