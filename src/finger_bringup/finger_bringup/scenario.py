"""Scenario files: one YAML that configures every node of the graph for one experiment.

A scenario (``config/scenarios/*.yaml``) has top-level keys ``name``, ``description``,
``duration`` (s of sim time), ``lockstep_delay`` (D) and one section per node
(``hand_sim_node``, ``impedance_controller``, ``ik_solver``, ``tendon_controller``) whose
values override that node's defaults in ``config/<node>.yaml``. The merged parameters are
validated by the nodes' own parameter dataclasses *before* anything starts, so a typo or an
out-of-range value is refused with the file and the key; the graph runner hands the same
merged parameters to the node processes and the embedded runner builds the same cores
from them.
"""
from __future__ import annotations

import copy
import importlib
import os
from dataclasses import dataclass

import yaml

from finger_core.config import dataclass_from_dict, load_yaml
from finger_core.errors import ConfigError

from .graph_spec import GRAPH, SCENARIO_KEYS, config_dir, node_defaults_file


def deep_merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in (override or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def node_parameter_classes(package: str):
    """``((prefix, dataclass), ...)`` declared by ``<package>.node_params.NODE_PARAMETERS``."""
    return importlib.import_module(f'{package}.node_params').NODE_PARAMETERS


def validate_node_parameters(package: str, params: dict, source: str, section: str):
    """Build every parameter dataclass of a node from its merged parameters, or raise.

    Returns ``{class name: instance}``. Keys that no dataclass of the node knows are refused.
    """
    classes = node_parameter_classes(package)
    out = {}
    known: set[str] = set()
    for prefix, cls in classes:
        import dataclasses
        names = {f.name for f in dataclasses.fields(cls)}
        if prefix:
            sub = params.get(prefix, {})
            known.add(prefix)
        else:
            sub = {k: v for k, v in params.items() if k in names}
            known |= names
        out[cls.__name__] = dataclass_from_dict(cls, sub, prefix=f'{section}.{prefix}' if prefix else section,
                                                source=source)
    unknown = sorted(set(params) - known)
    if unknown:
        raise ConfigError(f'{section}.{unknown[0]}', 'unknown parameter', source)
    return out


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def as_parameters(package: str, instances: dict) -> dict:
    """Nested ROS parameters (exact types, lists for tuples) from validated dataclasses."""
    import dataclasses
    out: dict = {}
    for prefix, cls in node_parameter_classes(package):
        d = _plain(dataclasses.asdict(instances[cls.__name__]))
        if prefix:
            out[prefix] = d
        else:
            out.update(d)
    return out


def load_node_defaults(name: str) -> dict:
    path = node_defaults_file(name)
    data = load_yaml(path)
    if set(data) != {name} or not isinstance(data[name], dict) or 'ros__parameters' not in data[name]:
        raise ConfigError(name, "file must hold '<node_name>: ros__parameters: {...}'", path)
    return data[name]['ros__parameters'] or {}


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float
    lockstep_delay: int
    source: str
    params: dict          # node name -> merged ROS parameters (nested dicts)
    config: dict          # node name -> {dataclass name: validated instance}
    raw: dict

    @property
    def sim_config(self):
        return self.config['hand_sim_node']['SimConfig']

    @property
    def control_dt(self) -> float:
        return self.sim_config.physics.control_dt

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.control_dt))

    def params_file_text(self, name: str) -> str:
        """The node's parameters as a ROS 2 ``--params-file`` YAML document."""
        return yaml.safe_dump({name: {'ros__parameters': self.params[name]}}, sort_keys=True)

    def write_params_files(self, directory: str) -> dict[str, str]:
        os.makedirs(directory, exist_ok=True)
        paths = {}
        for spec in GRAPH:
            path = os.path.join(directory, f'{spec.name}.yaml')
            with open(path, 'w', encoding='utf-8') as fh:
                fh.write(self.params_file_text(spec.name))
            paths[spec.name] = path
        return paths


def scenario_path(name_or_path: str) -> str:
    if os.path.isfile(name_or_path):
        return name_or_path
    cand = os.path.join(config_dir(), 'scenarios', f'{name_or_path}.yaml')
    if os.path.isfile(cand):
        return cand
    raise ConfigError('<file>', 'scenario file not found (give a path or the name of a file in '
                      f'{os.path.join(config_dir(), "scenarios")})', name_or_path)


def list_scenarios() -> list[str]:
    d = os.path.join(config_dir(), 'scenarios')
    return sorted(f[:-5] for f in os.listdir(d) if f.endswith('.yaml'))


def load_scenario(name_or_path: str, overrides: dict | None = None) -> Scenario:
    """Load, merge with the node defaults and validate a scenario (ConfigError names file+key)."""
    path = scenario_path(name_or_path)
    raw = deep_merge(load_yaml(path), overrides or {})
    if 'plant' in raw:  # plant preset (config/plants/, finger_bringup.plants) under the scenario's sections
        from .plants import plant_sections
        raw = deep_merge(plant_sections(raw['plant'], path), raw)
    nodes = {s.name for s in GRAPH}
    unknown = sorted(set(raw) - nodes - set(SCENARIO_KEYS))
    if unknown:
        raise ConfigError(unknown[0], f'unknown section (known: {", ".join(sorted(nodes | set(SCENARIO_KEYS)))})',
                          path)
    duration = raw.get('duration', 1.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration > 0:
        raise ConfigError('duration', f'must be a number of seconds > 0, got {duration!r}', path)
    delay = raw.get('lockstep_delay', 1)
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 1:
        raise ConfigError('lockstep_delay', f'must be an integer >= 1, got {delay!r}', path)
    params, config = {}, {}
    for spec in GRAPH:
        section = raw.get(spec.name) or {}
        if not isinstance(section, dict):
            raise ConfigError(spec.name, 'must be a mapping of parameters', path)
        merged = deep_merge(load_node_defaults(spec.name), section)
        if spec.name == 'hand_sim_node':
            merged['duration'] = float(duration)
            merged['lockstep_delay'] = int(delay)
        config[spec.name] = validate_node_parameters(spec.package, merged, path, spec.name)
        params[spec.name] = as_parameters(spec.package, config[spec.name])
    return Scenario(name=str(raw.get('name', os.path.splitext(os.path.basename(path))[0])),
                    description=str(raw.get('description', '')), duration=float(duration),
                    lockstep_delay=int(delay), source=path, params=params, config=config, raw=raw)
