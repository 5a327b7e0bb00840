"""``python -m finger_bringup.bag info|recover ...`` (see cli.py)."""
import sys

from .cli import main

sys.exit(main())
