"""Helpers for tests: the repository's configs as editable dicts."""

from __future__ import annotations

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


def read_config(name: str) -> dict:
    """A repository config as a dict, with its URDF path made absolute."""
    data = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    if "urdf" in data.get("robot", {}):
        data["robot"]["urdf"] = str((CONFIGS / data["robot"]["urdf"]).resolve())
    return data
