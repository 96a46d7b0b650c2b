"""Shared fixtures."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml


@pytest.fixture
def scene_file(tmp_path):
    """write(config_dict) -> path of a YAML file holding it."""

    def write(data: dict, name: str = "scene.yaml") -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(copy.deepcopy(data), sort_keys=False))
        return path

    return write
