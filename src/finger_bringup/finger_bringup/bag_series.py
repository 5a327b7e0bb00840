"""The time series of a recorded graph run, from its rosbag2 MCAP bag (read with ``rosbags``),
so a graph run and an embedded run are compared on equal terms (same metrics, same plots).

Each row is one simulation step (the header stamp of ``/joint_states``); the other topics are
joined on their stamps. Derived columns are computed with the same functions the embedded
runner uses (``xe = FK(θe)`` by Eq. 12; ``contact`` from ``loop.CONTACT_FORCE``).
"""
from __future__ import annotations

import numpy as np

from finger_core.geometry import FingerGeometry
from finger_core.kinematics import forward_kinematics
from finger_ros.stamps import stamp_to_ns

from .loop import CONTACT_FORCE
from .scenario import Scenario
from .timeseries import TimeSeries


def read_topics(bag_dir: str, topics: list[str]) -> dict[str, dict[int, object]]:
    """``{topic: {stamp_ns: message}}`` for the stamped ``topics`` of a rosbag2 bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, dict[int, object]] = {t: {} for t in topics}
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out[conn.topic][stamp_to_ns(msg.header.stamp)] = msg
    return out


def timeseries_from_bag(bag_dir: str, scenario: Scenario) -> TimeSeries:
    topics = ['/joint_states', '/fingertip_wrench', '/tendon_states', '/environment_pose',
              '/tendon_commands', '/fingertip_reference', '/fingertip_desired', '/joint_desired',
              '/joint_reference', '/impedance_controller/adaptive_state']
    data = read_topics(bag_dir, topics)
    steps = sorted(data['/joint_states'])
    if not steps:
        raise ValueError(f'{bag_dir}: no /joint_states messages')
    dt_ns = int(round(scenario.control_dt * 1e9))
    ts = TimeSeries(len(steps))
    fd = np.asarray(scenario.config['impedance_controller']['ImpedanceNodeParams'].desired_force, dtype=float)
    geom = FingerGeometry()
    nan3, nan4 = np.full(3, np.nan), np.full(4, np.nan)

    def get(topic, ns):
        return data[topic].get(ns)

    for i, ns in enumerate(steps):
        js = data['/joint_states'][ns]
        q = np.array(js.position, dtype=float)
        w = get('/fingertip_wrench', ns)
        fe = np.array([w.wrench.force.x, w.wrench.force.y, w.wrench.force.z]) if w else nan3
        tst = get('/tendon_states', ns)
        env = get('/environment_pose', ns)
        cmd = get('/tendon_commands', ns)
        xr = get('/fingertip_reference', ns)
        xd = get('/fingertip_desired', ns)
        thd = get('/joint_desired', ns)
        thr = get('/joint_reference', ns)
        ad = get('/impedance_controller/adaptive_state', ns)
        named = dict(zip(ad.name, ad.position)) if ad else {}

        def axes(key):
            vals = [named.get(f'{key}_{a}') for a in 'xyz']
            return np.array([np.nan if v is None else v for v in vals], dtype=float)

        ts.set_row(i, k=ns // dt_ns, t=(ns // dt_ns) * scenario.control_dt,
                   theta_d=np.array(thd.position) if thd else nan4, theta_e=q,
                   theta_r=np.array(thr.position) if thr else nan4,
                   xd=np.array([xd.point.x, xd.point.y, xd.point.z]) if xd else nan3,
                   xe=forward_kinematics(q, geom),
                   xr=np.array([xr.point.x, xr.point.y, xr.point.z]) if xr else nan3,
                   fd=axes('fd') if 'fd_x' in named else fd, fe=fe,
                   spool=np.array(tst.position) if tst else nan4,
                   cmd=np.array(cmd.position) if cmd else nan4,
                   tension=np.array(tst.effort) if tst else nan4,
                   env=np.array([env.pose.position.x, env.pose.position.y, env.pose.position.z]) if env else nan3,
                   contact=float(np.linalg.norm(fe) > CONTACT_FORCE) if w else np.nan,
                   g=axes('g'), kp=axes('kp'), kv=axes('kv'))
    return ts
