import os
import sys

# the helpers module sim_helpers.py beside the tests (pytest runs with --import-mode=importlib)
sys.path.insert(0, os.path.dirname(__file__))
