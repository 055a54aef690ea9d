"""A Cyclone DDS peer of the node, with types generated from our `.msg` files.

Usage: dds_interop.py BAG NODE_FQN SWEEPS
1. publishes the bag's /tf_static and /map (as /hd_map) latched (reliable, transient local),
   prints `latched` and waits for a line on stdin (the node is started meanwhile: late join);
2. publishes the bag's /tf and its first SWEEPS point clouds on /lidar_cyclone, while reading
   the node's ~/debug/processing_time_ms, ~/output/actors and /diagnostics;
3. prints one JSON line: the stamps of the debug and actors messages, the number of actors and
   the newest diagnostics values.
"""

import json
import os
import sys
import time

import numpy as np
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.highlevel import AnyReader

import gen_idl

TYPES = gen_idl.load([
    "tf2_msgs/msg/TFMessage", "grid_map_msgs/msg/GridMap", "sensor_msgs/msg/PointCloud2",
    "autoware_internal_debug_msgs/msg/Float64Stamped", "diagnostic_msgs/msg/DiagnosticArray",
    "interaction_transformer_msgs/msg/PredictedActors",
])


def convert(value, cls):
    """A rosbags message as an instance of the generated Cyclone class `cls`."""
    kwargs = {}
    for field, element, kind, _ in gen_idl.parse(cls_type[cls]):
        v = getattr(value, field)
        if element in gen_idl.PRIMITIVES:
            kwargs[field] = v.tolist() if isinstance(v, np.ndarray) else v
        elif kind == "single":
            kwargs[field] = convert(v, TYPES[element])
        else:
            kwargs[field] = [convert(x, TYPES[element]) for x in v]
    return cls(**kwargs)


cls_type = {cls: name for name, cls in TYPES.items()}


def main():
    bag, node_fqn, sweeps = sys.argv[1], sys.argv[2], int(sys.argv[3])
    with AnyReader([__import__("pathlib").Path(bag)]) as reader:
        msgs = {}
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    tf_t, map_t, cloud_t = (TYPES[t] for t in (
        "tf2_msgs/msg/TFMessage", "grid_map_msgs/msg/GridMap", "sensor_msgs/msg/PointCloud2"))
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                  Policy.History.KeepLast(1))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
                   Policy.History.KeepLast(100))
    static_w = DataWriter(dp, Topic(dp, "rt/tf_static", tf_t), qos=latched)
    map_w = DataWriter(dp, Topic(dp, "rt/hd_map", map_t), qos=latched)
    static_w.write(convert(msgs["/tf_static"][0], tf_t))
    map_w.write(convert(msgs["/map"][0], map_t))
    print("latched", flush=True)
    sys.stdin.readline()

    debug_r = DataReader(dp, Topic(dp, f"rt{node_fqn}/debug/processing_time_ms",
                                   TYPES["autoware_internal_debug_msgs/msg/Float64Stamped"]), qos=reliable)
    actors_r = DataReader(dp, Topic(dp, f"rt{node_fqn}/output/actors",
                                    TYPES["interaction_transformer_msgs/msg/PredictedActors"]), qos=reliable)
    diag_r = DataReader(dp, Topic(dp, "rt/diagnostics", TYPES["diagnostic_msgs/msg/DiagnosticArray"]),
                        qos=reliable)
    tf_w = DataWriter(dp, Topic(dp, "rt/tf", tf_t), qos=reliable)
    cloud_w = DataWriter(dp, Topic(dp, "rt/lidar_cyclone", cloud_t), qos=reliable)
    clouds = [convert(m, cloud_t) for m in msgs["/lidar/points"][:sweeps]]
    time.sleep(2.0)  # discovery
    for m in msgs["/tf"]:
        tf_w.write(convert(m, tf_t))
    time.sleep(0.2)
    for c in clouds:
        cloud_w.write(c)
        time.sleep(0.3)

    stamps, actor_stamps, actors, diagnostics = [], [], 0, {}
    deadline = time.time() + 10.0
    while time.time() < deadline and (len(stamps) < sweeps or len(actor_stamps) < sweeps
                                      or diagnostics.get("frames_published") != str(sweeps)):
        for s in debug_r.take(N=100):
            if not isinstance(s, InvalidSample):
                stamps.append([s.stamp.sec, s.stamp.nanosec])
        for s in actors_r.take(N=100):
            if not isinstance(s, InvalidSample):
                actor_stamps.append([s.header.stamp.sec, s.header.stamp.nanosec])
                actors += len(s.actors)
        for s in diag_r.take(N=100):
            if not isinstance(s, InvalidSample):
                diagnostics = {kv.key: kv.value for kv in s.status[0].values}
        time.sleep(0.05)
    print(json.dumps({"stamps": stamps, "actor_stamps": actor_stamps, "actors": actors,
                      "diagnostics": diagnostics}), flush=True)


if __name__ == "__main__":
    main()
