"""Parameters of the ``tendon_controller`` node (ROS-free)."""
from .position_control import TendonControllerParams

#: (prefix, dataclass) pairs the node declares as parameters; '' = top level.
NODE_PARAMETERS = (('', TendonControllerParams),)
