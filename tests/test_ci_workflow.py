"""The GitHub Actions workflow runs exactly what every CI of the project runs: ``bash .ci/run``
(bootstrap, then ``make test``), on Ubuntu 24.04 with Python 3.11 (issue 13). It cannot run
here, so this checks its shape."""
import os

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_workflow_runs_dot_ci_run_on_ubuntu_24_04_with_python_3_11():
    with open(os.path.join(ROOT, '.github', 'workflows', 'ci.yml'), encoding='utf-8') as fh:
        wf = yaml.safe_load(fh)
    assert True in wf or 'on' in wf                           # YAML 1.1 reads the key `on` as True
    (job,) = wf['jobs'].values()
    assert job['runs-on'] == 'ubuntu-24.04'
    steps = job['steps']
    setup = [s for s in steps if str(s.get('uses', '')).startswith('actions/setup-python@')]
    assert [str(s['with']['python-version']) for s in setup] == ['3.11']
    assert [s['run'] for s in steps if 'run' in s] == ['bash .ci/run']
    with open(os.path.join(ROOT, '.ci', 'run'), encoding='utf-8') as fh:
        assert fh.read().rstrip().splitlines()[-1] == 'make test'
