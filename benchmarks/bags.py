"""Reading ROS bags (issue 18 target): a 100 000-message JointState topic of 7 joints in at most 10 s.

For each bag format (ROS 1, ROS 2 sqlite3, ROS 2 MCAP) one bag is written with rosbags' own
writer, then read with ``segpromp.io.read_bag``. The peer is the bare rosbags loop a user
would write (``AnyReader`` + ``deserialize`` of every message, positions appended to a
list), timed in the same run; the ratio shows what segpromp's extraction, sorting,
de-duplication and gap report cost on top.

Usage: ``python benchmarks/bags.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from _common import emit
from segpromp import io


def progress(message: str) -> None:
    print(f"[bags bench] {message}", file=sys.stderr, flush=True)


def write_joint_states(folder: Path, fmt: str, n_messages: int, n_joints: int = 7) -> Path:
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    types = store.types
    names = [f"joint_{j}" for j in range(n_joints)]
    header_fields = types["std_msgs/msg/Header"].__dataclass_fields__

    def messages():
        for i in range(n_messages):
            sec, nanosec = divmod(i * 1_000_000, 1_000_000_000)  # 1 kHz
            header = {"stamp": types["builtin_interfaces/msg/Time"](sec=sec + 1, nanosec=nanosec), "frame_id": ""}
            if "seq" in header_fields:
                header["seq"] = i
            position = np.sin(0.001 * i + np.arange(n_joints))
            yield (sec + 1) * 10**9 + nanosec, types["sensor_msgs/msg/JointState"](
                header=types["std_msgs/msg/Header"](**header), name=names, position=position,
                velocity=np.zeros(n_joints), effort=np.zeros(0))

    msgtype = "sensor_msgs/msg/JointState"
    if fmt == "ros1":
        path = folder / "joints.bag"
        with Writer1(path) as writer:
            connection = writer.add_connection("/joint_states", msgtype, typestore=store)
            for stamp, message in messages():
                writer.write(connection, stamp, store.serialize_ros1(message, msgtype))
        return path
    path = folder / f"joints_{fmt}"
    plugin = StoragePlugin.SQLITE3 if fmt == "ros2-sqlite3" else StoragePlugin.MCAP
    with Writer2(path, version=9, storage_plugin=plugin) as writer:
        connection = writer.add_connection("/joint_states", msgtype, typestore=store)
        for stamp, message in messages():
            writer.write(connection, stamp, store.serialize_cdr(message, msgtype))
    return path


def bare_rosbags(path: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    rows = []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        connections = [c for c in reader.connections if c.topic == "/joint_states"]
        for connection, _, raw in reader.messages(connections=connections):
            rows.append(reader.deserialize(raw, connection.msgtype).position)
    return len(rows)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="10 000 messages instead of 100 000")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    n_messages = 10_000 if args.quick else 100_000
    result: dict[str, Any] = {"benchmark": "bags", "n_messages": n_messages, "n_joints": 7, "target_seconds": 10.0}
    with tempfile.TemporaryDirectory() as name:
        for fmt in ("ros1", "ros2-sqlite3", "ros2-mcap"):
            progress(f"{fmt}: writing {n_messages} JointState messages")
            bag = write_joint_states(Path(name), fmt, n_messages)
            progress(f"{fmt}: reading")
            start = time.perf_counter()
            recording = io.read_bag(bag, "/joint_states")
            ours = time.perf_counter() - start
            start = time.perf_counter()
            count = bare_rosbags(bag)
            peer = time.perf_counter() - start
            assert recording.y.shape == (n_messages, 7) and count == n_messages
            result[fmt] = {"read_bag_seconds": ours, "peer_bare_rosbags_loop_seconds": peer, "ratio_ours_over_peer": ours / peer}
    return emit(result, args.out)


if __name__ == "__main__":
    main()
