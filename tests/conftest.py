import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))


@pytest.fixture
def graph_env():
    """(domain, environment) of a fresh ROS domain for one test's processes."""
    from finger_bringup.testing import ros_env, unique_domain_id
    domain = unique_domain_id()
    return domain, ros_env(domain)
