"""The trainer image's package list (docker/trainer-requirements.txt, installed in a layer of its
own before gridsim-client itself with --no-deps) is client-py's dependencies plus its `ray` extra:
a dependency added to pyproject.toml but not there would be missing from the image."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _requirements(lines: list[str]) -> set[str]:
    return {" ".join(line.split()) for line in lines if line.strip() and not line.lstrip().startswith("#")}


def test_trainer_requirements_are_the_client_dependencies_and_ray():
    project = tomllib.loads((ROOT / "client-py" / "pyproject.toml").read_text())["project"]
    expected = _requirements(project["dependencies"] + project["optional-dependencies"]["ray"])
    listed = _requirements((ROOT / "docker" / "trainer-requirements.txt").read_text().splitlines())
    assert listed == expected, f"only in docker/trainer-requirements.txt: {sorted(listed - expected)}; only in pyproject.toml: {sorted(expected - listed)}"
