"""config/*.yaml stay in step with the code that has the same defaults.

* ``comfort_monitor*.yaml`` (the node's parameter files) against the one parameter table,
  ``trc_monitor.monitor.config.PARAMETERS``: every key a parameter, every value its default
  (the per-line files differ only in the line's own settings), every ``# [low, high]`` comment
  the table's bounds.
* ``comfort.yaml`` (the comfort core's defaults, ``trc wz``) against the defaults of the comfort
  settings records, which hold the same numbers for callers that pass none.
"""
import dataclasses
import math
import re
from pathlib import Path

import pytest
import yaml

from trc_monitor.base.resources import COMFORT_KEYS, comfort_defaults
from trc_monitor.comfort.distance import TraverseSettings
from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.rolling import WindowSettings
from trc_monitor.monitor.config import PARAMETERS, build_config, check_param

CONFIG = Path(__file__).resolve().parents[1] / 'config'
#: what a per-line parameter file is for: the line, its vehicle, the sensor mounting, the origin
LINE_KEYS = {'line', 'vehicle', 'vertical_axis', 'lateral_axis', 'start_chainage_m'}
NODE_FILES = sorted(CONFIG.glob('comfort_monitor*.yaml'))


def _params(path):
    return yaml.safe_load(path.read_text())['/**']['ros__parameters']


def _default(name):
    spec = PARAMETERS[name]
    return comfort_defaults()[name] if spec.default is None else spec.default


def test_there_are_node_parameter_files():
    assert [p.name for p in NODE_FILES] == ['comfort_monitor.isfahan_line1.yaml',
                                            'comfort_monitor.tehran_line1.yaml',
                                            'comfort_monitor.yaml']


def test_the_generic_parameter_file_gives_every_default_it_names():
    values = _params(CONFIG / 'comfort_monitor.yaml')
    assert set(values) <= set(PARAMETERS)
    for name, v in values.items():
        d = _default(name)
        assert check_param(name, v) == d, (name, v, d)
    build_config(values)


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: p.name)
def test_a_line_file_differs_from_the_defaults_only_in_the_line_settings(path):
    values = _params(path)
    generic = _params(CONFIG / 'comfort_monitor.yaml')
    assert set(values) - set(generic) <= {'start_chainage_m'}
    assert set(generic) <= set(values)
    for name, v in values.items():
        v = check_param(name, v)
        if name not in LINE_KEYS:
            assert v == _default(name), (path.name, name, v)
    cfg = build_config(values)
    if path.name != 'comfort_monitor.yaml':
        assert path.name == f'comfort_monitor.{cfg.line.name}.yaml'


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: p.name)
def test_bounds_in_the_comments_are_the_tables(path):
    seen = 0
    for line in path.read_text().splitlines():
        m = re.match(r'^\s+(\w+): .*# \[([-\d.e]+), ([-\d.e]+)\]', line)
        if m:
            spec = PARAMETERS[m.group(1)]
            assert (float(m.group(2)), float(m.group(3))) == (spec.low, spec.high), line
            seen += 1
    assert seen >= 5


def test_comfort_yaml_is_what_the_comfort_records_default_to():
    conf = comfort_defaults()
    assert set(conf) == set(COMFORT_KEYS)
    for record in (WindowSettings, TraverseSettings, GridSettings):
        fields = {f.name: f.default for f in dataclasses.fields(record)}
        for k, v in conf.items():
            if k in fields:
                assert math.isclose(fields[k], v), (record.__name__, k, fields[k], v)
