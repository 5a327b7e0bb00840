"""``python -m finger_bringup.report --scenarios`` takes scenario files as well as names
(issue 14: a path crashed with NotADirectoryError), and refuses what it cannot use with exit 2
naming the flag, without a traceback."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import yaml

from finger_bringup.graph_spec import config_dir


def _report(*args, cwd):
    return subprocess.run([sys.executable, '-m', 'finger_bringup.report', '--controllers', 'adaptive',
                           '--no-plots', *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300)


def _scenario_file(path, name, duration=0.05):
    with open(os.path.join(config_dir(), 'scenarios', 'free_space.yaml'), encoding='utf-8') as fh:
        data = yaml.safe_load(fh)
    data.update(name=name, duration=duration)
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_scenario_file_path_is_reported_under_its_name(tmp_path):
    f = _scenario_file(tmp_path / 'elsewhere' / 'mine.yaml' if False else tmp_path / 'mine.yaml', 'my_free_space')
    out = tmp_path / 'report'
    r = _report('--scenarios', f, '--out', out, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    results = json.loads((out / 'results.json').read_text())
    assert list(results) == ['my_free_space']
    assert results['my_free_space']['adaptive']['kind'] == 'free_space'
    assert '### my_free_space (free_space)' in (out / 'report.md').read_text()
    rows = (out / 'my_free_space' / 'adaptive' / 'timeseries.csv').read_text().splitlines()
    assert len(rows) == 1 + 51                       # header + steps 0..50 of 1 ms


def test_two_entries_of_one_scenario_and_a_directory_exit_2_naming_the_flag(tmp_path):
    a = _scenario_file(tmp_path / 'a.yaml', 'twin')
    b = _scenario_file(tmp_path / 'b.yaml', 'twin')
    for args in (('--scenarios', a, b), ('--scenarios', tmp_path)):
        r = _report(*args, '--out', tmp_path / 'report', cwd=tmp_path)
        assert r.returncode == 2, r.stdout + r.stderr
        assert '--scenarios' in r.stderr and 'Traceback' not in r.stderr, r.stderr
    assert not (tmp_path / 'report' / 'results.json').exists()
