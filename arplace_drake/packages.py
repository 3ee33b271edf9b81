"""The project's model package (``package://arplace/...``) and a Parser that resolves it."""

from __future__ import annotations

import functools
import importlib.resources
import pathlib

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from arplace_drake.errors import ArplaceError


class ModelError(ArplaceError, RuntimeError):
    """A model file that does not parse or lacks what the project needs."""


@functools.cache
def models_dir() -> pathlib.Path:
    """The folder holding the models and package.xml, in a checkout or an installed wheel."""
    return pathlib.Path(str(importlib.resources.files("arplace_drake.models")))


def MakeParser(plant: MultibodyPlant) -> Parser:
    """A Parser that resolves ``package://arplace/...``."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    return parser


def shipped_model(robot_name: str) -> pathlib.Path | None:
    """The fitted, calibrated ARPLACE model that ships for a built-in robot, or None.

    ``models/arplace/<robot>.npz``: the PDM ``arplace demo --robot <robot>`` fits at the demo
    profile, seed 0, with its map calibration fitted on 16,000 trials instead of the demo's 2,600
    (``scripts/make_default_models.py`` writes them; ``models/arplace/README.md`` says from which
    commit), so that a fresh install runs an ARPLACE episode before any demo.
    """
    path = models_dir() / "arplace" / f"{robot_name}.npz"
    return path if path.is_file() else None
