"""``--set KEY=1e6`` reads as a number (issue #12 item 6), as ``--grid`` and YAML files do, and a
refused ``--set`` value is reported against ``--set``, not the scenario file."""
from __future__ import annotations

from finger_bringup.report import main, parse_set


def test_set_reads_exponent_numbers_as_numbers():
    out = parse_set(['a.b=1e6', 'a.c=2.7e+6', 'a.d=-3E-2', 'a.e=adaptive', 'a.f=5', 'a.g=[1, 2]'])
    assert out == {'a': {'b': 1e6, 'c': 2.7e6, 'd': -0.03, 'e': 'adaptive', 'f': 5, 'g': [1, 2]}}
    assert isinstance(out['a']['b'], float) and isinstance(out['a']['f'], int)


def test_a_refused_set_value_names_the_set_flag(capsys, tmp_path):
    rc = main(['--scenarios', 'contact_10k', '--controllers', 'adaptive', '--no-plots', '--out', str(tmp_path),
               '--set', 'hand_sim_node.tendons.stiffness=-1e6'])
    err = capsys.readouterr().err
    assert rc == 2
    assert '--set' in err and 'hand_sim_node.tendons.stiffness' in err and 'contact_10k.yaml' not in err, err
    assert 'Traceback' not in err
