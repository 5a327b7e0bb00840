"""Plant presets: ``config/plants/<name>.yaml``, selected by a scenario's ``plant:`` key.

A preset file holds ``description``, ``documented_stiffness`` (N/m, the fingertip stiffness
along the contact normal at the contact pose, measured by ``tests/test_plants.py``) and node
sections (``hand_sim_node``, ``tendon_controller``, ...) that are merged *under* the
scenario's own sections: a scenario value always wins over the preset's. ``compliant`` is
today's default plant (no section: bit-identical results), ``stiff`` the finger of
docs/model.md "Stiffness presets".
"""
from __future__ import annotations

import os

from finger_core.config import load_yaml
from finger_core.errors import ConfigError

from .graph_spec import GRAPH, config_dir

#: the plant of a scenario without a ``plant:`` key
DEFAULT_PLANT = 'compliant'
_META = ('description', 'documented_stiffness')


def plants_dir() -> str:
    return os.path.join(config_dir(), 'plants')


def list_plants() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(plants_dir()) if f.endswith('.yaml'))


def load_plant(name, source: str = '<scenario>') -> dict:
    """The preset ``name`` as a dict (ConfigError on key ``plant`` of ``source`` if unknown/bad)."""
    if not isinstance(name, str) or not name or '/' in name or name.startswith('.'):
        raise ConfigError('plant', f'must be the name of a preset in {plants_dir()}, got {name!r}', source)
    path = os.path.join(plants_dir(), f'{name}.yaml')
    if not os.path.isfile(path):
        raise ConfigError('plant', f'unknown plant preset {name!r} (known: {", ".join(list_plants())})', source)
    data = load_yaml(path) or {}
    nodes = {s.name for s in GRAPH}
    unknown = sorted(set(data) - nodes - set(_META))
    if unknown:
        raise ConfigError(unknown[0], f'unknown section of a plant preset (allowed: '
                          f'{", ".join(_META + tuple(sorted(nodes)))})', path)
    for node in nodes & set(data):
        if not isinstance(data[node], dict):
            raise ConfigError(node, 'must be a mapping of parameters', path)
    return data


def plant_sections(name, source: str = '<scenario>') -> dict:
    """Only the node sections of preset ``name`` (what is merged under a scenario)."""
    return {k: v for k, v in load_plant(name, source).items() if k not in _META}


def documented_stiffness(name: str) -> float:
    """The preset's documented fingertip stiffness along n (N/m)."""
    return float(load_plant(name)['documented_stiffness'])
