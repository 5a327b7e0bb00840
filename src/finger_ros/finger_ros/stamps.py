"""Sim-time stamps: step k of a run is stamped k·control_dt exactly (integer nanoseconds)."""
from builtin_interfaces.msg import Time


def step_to_stamp(k: int, control_dt_ns: int) -> Time:
    """Header stamp of simulation step ``k``."""
    ns = int(k) * int(control_dt_ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_ns(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_to_step(stamp, control_dt_ns: int) -> int:
    """Step index of a stamp; ValueError if the stamp is not on the control grid."""
    ns = stamp_to_ns(stamp)
    k, rem = divmod(ns, int(control_dt_ns))
    if rem:
        raise ValueError(f'stamp {ns} ns is not a multiple of the control period {control_dt_ns} ns')
    return k
