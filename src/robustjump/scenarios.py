"""One entry point for every scenario file: the top-level ``system`` key picks the system.

``system = "climbing"`` (the default when the key is absent) is the climbing robot's
:class:`~robustjump.climbing.scenario.Scenario`; ``system = "throw"`` is the throwing arm's
:class:`~robustjump.throwing.scenario.ThrowScenario`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robustjump.climbing.scenario import Scenario
from robustjump.config import read_toml
from robustjump.errors import ConfigError
from robustjump.throwing.scenario import ThrowScenario

__all__ = ["SYSTEMS", "load_scenario", "system_of"]

#: Scenario class of each value of the top-level ``system`` key.
SYSTEMS: dict[str, type[Scenario] | type[ThrowScenario]] = {
    "climbing": Scenario,
    "throw": ThrowScenario,
}


def system_of(data: Mapping[str, Any]) -> str:
    """The ``system`` a scenario's nested mapping declares (``"climbing"`` when absent).

    Raises
    ------
    ConfigError
        If ``system`` is not one of :data:`SYSTEMS`.
    """
    name = data.get("system", "climbing") if isinstance(data, Mapping) else "climbing"
    if name not in SYSTEMS:
        raise ConfigError(f"system must be one of {sorted(SYSTEMS)}, got {name!r}")
    return str(name)


def load_scenario(source: str | Path | Mapping[str, Any]) -> Scenario | ThrowScenario:
    """The scenario of a TOML file or of nested mappings, of the system it declares.

    Parameters
    ----------
    source : path or mapping
        A TOML file, or its structure as nested dicts.

    Raises
    ------
    ConfigError
        If the file cannot be read, the system is unknown, or any key or value is invalid.
    """
    data = source if isinstance(source, Mapping) else read_toml(source)
    cls = SYSTEMS[system_of(data)]
    return cls.from_dict(data)
