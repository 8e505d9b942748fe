"""The schema of ``mas reproduce all``'s ``results.json`` (validated before it is written)."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Machine(_Strict):
    summary: str
    cpus: Optional[int]
    memory_gib: Optional[float]
    platform: str
    python: str


class Claim(_Strict):
    id: str
    experiment: Literal["fig7", "table1", "fig13", "fig15", "neural"]
    text: str
    paper: str
    ours: str
    per_seed: list[bool]
    held: str


class Interval(_Strict):
    mean: Optional[float]
    ci95: Optional[float]
    n: int


class Version(_Strict):
    experiments: list[str]
    tables: dict
    claims: list[Claim]
    pngs: dict[str, list[str]]
    command: Optional[str] = None     # what measured this version
    wall_s: Optional[float] = None


class Results(_Strict):
    schema_version: Literal[1] = Field(alias="schema")
    command: str
    seeds: int
    wall_s: float
    machine: Machine
    packages: dict[str, str]
    versions: dict[str, Version]
    calibration: Optional[dict] = None
