"""A Cyclone DDS subscriber of the node's predictions, with types generated from our `.msg` files.

Usage: dds_actors.py TOPIC COUNT TIMEOUT_S
Creates a reliable reader of interaction_transformer_msgs/PredictedActors on TOPIC, prints
`ready`, then collects samples until COUNT arrived or TIMEOUT_S passed, and prints one JSON line:
a list of messages, each {"stamp": [sec, nanosec], "frame_id", "actors": [{id, class, score,
x, y, z, qz, qw, length, width, height, trajectory: [[sec, nanosec, x, y, yaw], ...]}]}.
"""

import json
import os
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import gen_idl

ACTORS = "interaction_transformer_msgs/msg/PredictedActors"


def actor(a):
    p, q = a.pose.position, a.pose.orientation
    return {
        "track_id": a.track_id, "class": a.classification.value, "score": a.score,
        "x": p.x, "y": p.y, "z": p.z, "qz": q.z, "qw": q.w,
        "length": a.length, "width": a.width, "height": a.height,
        "trajectory": [[w.time_from_start.sec, w.time_from_start.nanosec, w.x, w.y, w.yaw]
                       for w in a.trajectory],
    }


def main():
    topic, count, timeout_s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    types = gen_idl.load([ACTORS])
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(100))
    reader = DataReader(dp, Topic(dp, f"rt{topic}", types[ACTORS]), qos=qos)
    print("ready", flush=True)
    received = []
    deadline = time.time() + timeout_s
    while time.time() < deadline and len(received) < count:
        for s in reader.take(N=100):
            if not isinstance(s, InvalidSample):
                received.append({
                    "stamp": [s.header.stamp.sec, s.header.stamp.nanosec],
                    "frame_id": s.header.frame_id,
                    "actors": [actor(a) for a in s.actors],
                })
        time.sleep(0.02)
    print(json.dumps(received), flush=True)


if __name__ == "__main__":
    main()
