"""Parameters of the ``impedance_controller`` node (ROS-free)."""
from .stage import ImpedanceNodeParams

#: (prefix, dataclass) pairs the node declares as parameters; '' = top level.
NODE_PARAMETERS = (('', ImpedanceNodeParams),)
