"""Parameters of the ``ik_solver`` node (ROS-free)."""
from .solver import IKParams

#: (prefix, dataclass) pairs the node declares as parameters; '' = top level.
NODE_PARAMETERS = (('', IKParams),)
