"""ROS bags written with rosbags' own writers (ROS 1, ROS 2 sqlite3 and MCAP) and read back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags", reason="rosbags (extra segpromp[ros]) is not installed")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from segpromp import io  # noqa: E402
from segpromp.cli import main  # noqa: E402
from segpromp.exceptions import DataFileError  # noqa: E402

FORMATS = ["ros1", "ros2-sqlite3", "ros2-mcap"]


def _store(fmt: str) -> Any:
    return get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)


def write_bag(path: Path, fmt: str, topic: str, msgtype: str, messages: list[tuple[int, Any]]) -> Path:
    """Write ``(receive time in ns, message)`` pairs; returns the bag's path (a file or a ROS 2 folder)."""
    store = _store(fmt)
    if fmt == "ros1":
        path = path.with_suffix(".bag")
        with Writer1(path) as writer:
            connection = writer.add_connection(topic, msgtype, typestore=store)
            for received, message in messages:
                writer.write(connection, received, store.serialize_ros1(message, msgtype))
        return path
    plugin = StoragePlugin.SQLITE3 if fmt == "ros2-sqlite3" else StoragePlugin.MCAP
    with Writer2(path, version=9, storage_plugin=plugin) as writer:
        connection = writer.add_connection(topic, msgtype, typestore=store)
        for received, message in messages:
            writer.write(connection, received, store.serialize_cdr(message, msgtype))
    return path


def _header(store: Any, stamp: float) -> Any:
    time_type = store.types["builtin_interfaces/msg/Time"]
    header = store.types["std_msgs/msg/Header"]
    sec = int(np.floor(stamp))
    kwargs = {"stamp": time_type(sec=sec, nanosec=int(round((stamp - sec) * 1e9))), "frame_id": "base"}
    if "seq" in header.__dataclass_fields__:
        kwargs["seq"] = 0
    return header(**kwargs)


def joint_states(store: Any, stamps: list[float], joints: list[str], shuffle: bool = False) -> list[tuple[int, Any]]:
    message = store.types["sensor_msgs/msg/JointState"]
    out = []
    for i, stamp in enumerate(stamps):
        order = list(reversed(range(len(joints)))) if shuffle and i % 2 else list(range(len(joints)))
        position = np.array([10.0 * j + stamp for j in order])
        out.append((int(stamp * 1e9) + 5, message(header=_header(store, stamp), name=[joints[j] for j in order],
                                                  position=position, velocity=-position, effort=np.zeros(len(joints)))))
    return out


@pytest.mark.parametrize("fmt", FORMATS)
def test_joint_states_are_read_by_name_sorted_and_deduplicated_with_gaps_reported(tmp_path: Path, fmt: str) -> None:
    store = _store(fmt)
    stamps = [1.0, 1.1, 1.2, 1.15, 1.3, 1.3, 1.4, 3.0, 3.1]  # out of order, a repeat, a gap
    bag = write_bag(tmp_path / "arm", fmt, "/joint_states", "sensor_msgs/msg/JointState",
                    joint_states(store, stamps, ["shoulder", "elbow", "wrist"], shuffle=True))
    recording = io.read_bag(bag, "/joint_states")
    expected_t = np.array(sorted(set(stamps)))
    np.testing.assert_allclose(recording.t, expected_t, atol=1e-9)
    assert recording.names == ["shoulder", "elbow", "wrist"]
    np.testing.assert_allclose(recording.y, expected_t[:, None] + np.array([0.0, 10.0, 20.0]), atol=1e-9)
    assert recording.dropped == 1
    assert len(recording.gaps) == 1 and recording.gaps[0][0] == pytest.approx(1.4) and recording.gaps[0][1] == pytest.approx(3.0)
    from segpromp.batch import segment_file

    report = segment_file(str(bag), {"method": "peaks", "topic": "/joint_states"})["recording"]  # what segment prints
    assert report["dropped_repeated_stamps"] == 1 and len(report["gaps_seconds"]) == 1
    both = io.read_bag(bag, "/joint_states", fields=["position", "velocity"])
    assert both.names[3:] == ["shoulder.velocity", "elbow.velocity", "wrist.velocity"]
    np.testing.assert_allclose(both.y[:, 3:], -both.y[:, :3])


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("kind", ["PoseStamped", "TransformStamped", "WrenchStamped"])
def test_poses_transforms_and_wrenches(tmp_path: Path, fmt: str, kind: str) -> None:
    store = _store(fmt)
    types = store.types
    vector, quaternion = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Quaternion"]
    messages = []
    for i in range(5):
        stamp, a = 2.0 + 0.1 * i, float(i)
        header = _header(store, stamp)
        if kind == "PoseStamped":
            pose = types["geometry_msgs/msg/Pose"](position=types["geometry_msgs/msg/Point"](x=a, y=a + 1, z=a + 2),
                                                   orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
            message = types["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)
        elif kind == "TransformStamped":
            transform = types["geometry_msgs/msg/Transform"](translation=vector(x=a, y=a + 1, z=a + 2),
                                                             rotation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
            message = types["geometry_msgs/msg/TransformStamped"](header=header, child_frame_id="tool", transform=transform)
        else:
            wrench = types["geometry_msgs/msg/Wrench"](force=vector(x=a, y=a + 1, z=a + 2), torque=vector(x=-a, y=0.0, z=1.0))
            message = types["geometry_msgs/msg/WrenchStamped"](header=header, wrench=wrench)
        messages.append((int(stamp * 1e9), message))
    bag = write_bag(tmp_path / kind, fmt, "/data", f"geometry_msgs/msg/{kind}", messages)
    recording = io.read_bag(bag, "/data")
    if kind == "WrenchStamped":
        assert recording.names == ["fx", "fy", "fz", "tx", "ty", "tz"]
        np.testing.assert_allclose(recording.y[:, 3], -np.arange(5.0))
    else:
        assert recording.names == ["x", "y", "z", "qx", "qy", "qz", "qw"]
        np.testing.assert_allclose(recording.y[:, 6], 1.0)
    np.testing.assert_allclose(recording.y[:, :3], np.arange(5.0)[:, None] + np.array([0.0, 1.0, 2.0]))
    xyz = io.read_bag(bag, "/data", fields=["fx", "fy"] if kind == "WrenchStamped" else ["x", "z"])
    assert xyz.y.shape == (5, 2)


@given(stamps=st.lists(st.integers(1, 400), min_size=2, max_size=60))
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_any_arrival_order_gives_strictly_increasing_times(tmp_path_factory, stamps: list[int]) -> None:
    if len(set(stamps)) < 2:
        return
    folder = tmp_path_factory.mktemp("order")
    seconds = [0.01 * s + 100.0 for s in stamps]
    bag = write_bag(folder / "bag", "ros2-mcap", "/js", "sensor_msgs/msg/JointState",
                    joint_states(_store("ros2-mcap"), seconds, ["a", "b"]))
    recording = io.read_bag(bag, "/js")
    np.testing.assert_allclose(recording.t, sorted(set(seconds)), atol=1e-9)
    np.testing.assert_allclose(recording.y[:, 0], recording.t, atol=1e-9)
    assert recording.dropped == len(stamps) - len(set(stamps))


def test_bad_bags_and_topics_are_refused_with_the_reason(tmp_path: Path) -> None:
    store = _store("ros2-mcap")
    bag = write_bag(tmp_path / "bag", "ros2-mcap", "/js", "sensor_msgs/msg/JointState", joint_states(store, [1.0, 2.0], ["a"]))
    with pytest.raises(DataFileError, match=r"no topic '/nope'; its topics are \['/js'\]"):
        io.read_bag(bag, "/nope")
    with pytest.raises(DataFileError, match="fields for a JointState"):
        io.read_bag(bag, "/js", fields=["torque"])
    with pytest.raises(DataFileError, match="ROS bag"):
        io.read_trajectory(bag)
    broken = tmp_path / "broken.bag"
    broken.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 40)
    with pytest.raises(DataFileError, match="not a readable ROS bag"):
        io.read_bag(broken, "/js")
    strings = write_bag(tmp_path / "strings", "ros2-mcap", "/s", "std_msgs/msg/String",
                        [(1, store.types["std_msgs/msg/String"](data="hi")), (2, store.types["std_msgs/msg/String"](data="ho"))])
    with pytest.raises(DataFileError, match="not supported"):
        io.read_bag(strings, "/s")


def test_cli_commands_take_a_bag_with_a_topic(tmp_path: Path, capsys) -> None:
    store = _store("ros1")
    t = np.linspace(0.0, 6.0, 300)
    bag = write_bag(tmp_path / "demo", "ros1", "/joint_states", "sensor_msgs/msg/JointState",
                    joint_states(store, list(1.0 + t), ["j1", "j2"]))
    out = tmp_path / "seg.json"
    assert main(["segment", str(bag), "--topic", "/joint_states", "--method", "peaks", "--out", str(out)]) == 0
    assert out.is_file()
    assert main(["learn", str(bag), str(bag), "--topic", "/joint_states", "--n-basis", "8", "--out", str(tmp_path / "m.npz")]) == 0
    assert main(["plot", "recording", str(bag), "--topic", "/joint_states", "--fields", "velocity", "--out", str(tmp_path / "r.png")]) == 0
    capsys.readouterr()
    assert main(["segment", str(bag)]) == 2
    assert "--topic" in capsys.readouterr().err
