"""``python -m finger_bringup.bench [relay ROLE | options]``.

A relay process (``relay ROLE``) imports only rclpy and its stand-in, not the bench's cases
(MuJoCo, the controllers), so that the baseline's memory and start-up are a bare node's.
"""
import sys

if sys.argv[1:2] == ['relay']:
    from .relay_main import relay_main as _entry
    _argv = sys.argv[2:]
else:
    from .cli import main as _entry
    _argv = sys.argv[1:]

sys.exit(_entry(_argv))
