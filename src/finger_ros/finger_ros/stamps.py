"""Sim-time stamps: step k of a run is stamped k·control_dt exactly (integer nanoseconds).

The one stamp -> ns conversion of the project (rclpy messages, rosbags-decoded messages,
the fields read from serialized CDR): importing this module imports no ROS package.
"""


def sec_nanosec_to_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time given as its two fields."""
    return sec * 1_000_000_000 + nanosec


def stamp_to_ns(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (anything with ``sec``, ``nanosec``)."""
    return sec_nanosec_to_ns(int(stamp.sec), int(stamp.nanosec))


def step_to_stamp(k: int, control_dt_ns: int):
    """Header stamp (builtin_interfaces/Time) of simulation step ``k``."""
    from builtin_interfaces.msg import Time
    ns = int(k) * int(control_dt_ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_step(stamp, control_dt_ns: int) -> int:
    """Step index of a stamp; ValueError if the stamp is not on the control grid."""
    ns = stamp_to_ns(stamp)
    k, rem = divmod(ns, int(control_dt_ns))
    if rem:
        raise ValueError(f'stamp {ns} ns is not a multiple of the control period {control_dt_ns} ns')
    return k
