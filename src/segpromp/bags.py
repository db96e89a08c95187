"""Robot recordings from ROS bags: ROS 1 ``.bag`` and ROS 2 bags (sqlite3 and MCAP), no ROS install.

Read with `rosbags <https://gitlab.com/ternaris/rosbags>`_ (pure Python, extra
``segpromp[ros]``). One topic becomes one :class:`~segpromp.io.Recording`: times in
seconds from the messages' header stamps (the receive time for a message whose stamp is
zero), one column per value, named. Supported message types:

* ``sensor_msgs/JointState``: positions by joint name in the first message's order (later
  messages may list the joints in any order); ``fields`` adds ``velocity`` or ``effort``;
* ``geometry_msgs/PoseStamped`` and ``TransformStamped``: ``x, y, z, qx, qy, qz, qw``;
* ``geometry_msgs/WrenchStamped``: ``fx, fy, fz, tx, ty, tz``.

Messages are sorted by time, repeated stamps are dropped (the first kept), and gaps longer
than five median steps are reported in ``Recording.gaps``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._optional import require
from .exceptions import DataFileError

__all__ = ["read_bag", "is_bag"]

_POSE = ["x", "y", "z", "qx", "qy", "qz", "qw"]
_WRENCH = ["fx", "fy", "fz", "tx", "ty", "tz"]
_JOINT_FIELDS = ("position", "velocity", "effort")


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a ROS bag: a ``.bag`` or ``.mcap`` file, or a ROS 2 bag folder (``metadata.yaml``)."""
    path = Path(path)
    return path.suffix.lower() in (".bag", ".mcap", ".db3") or (path.is_dir() and (path / "metadata.yaml").is_file())


def _vector(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _quaternion(q: Any) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def _extractor(msgtype: str, first: Any, fields: Sequence[str] | None) -> tuple[list[str], Callable[[Any], list[float]]]:
    """Column names and a function from a message to its values, for one message type."""
    kind = msgtype.replace("/msg/", "/")
    if kind == "sensor_msgs/JointState":
        chosen = list(fields) if fields else ["position"]
        unknown = sorted(set(chosen) - set(_JOINT_FIELDS))
        if unknown:
            raise DataFileError(f"fields for a JointState topic are {', '.join(_JOINT_FIELDS)}; got {unknown}")
        joints = list(first.name)
        names = [joint if field == "position" else f"{joint}.{field}" for field in chosen for joint in joints]

        def joint_values(message: Any) -> list[float]:
            order = {name: i for i, name in enumerate(message.name)}
            missing = [joint for joint in joints if joint not in order]
            if missing:
                raise DataFileError(f"a JointState message lacks joint(s) {missing} of the first message")
            values = []
            for field in chosen:
                array = np.asarray(getattr(message, field), dtype=np.float64)
                if array.size != len(message.name):
                    raise DataFileError(f"a JointState message has {array.size} {field} value(s) for {len(message.name)} joints")
                values.extend(array[[order[joint] for joint in joints]])
            return values

        return names, joint_values
    if kind == "geometry_msgs/PoseStamped":
        names, get = _POSE, lambda m: _vector(m.pose.position) + _quaternion(m.pose.orientation)
    elif kind == "geometry_msgs/TransformStamped":
        names, get = _POSE, lambda m: _vector(m.transform.translation) + _quaternion(m.transform.rotation)
    elif kind == "geometry_msgs/WrenchStamped":
        names, get = _WRENCH, lambda m: _vector(m.wrench.force) + _vector(m.wrench.torque)
    else:
        raise DataFileError(
            f"message type {msgtype} is not supported; use JointState, PoseStamped, TransformStamped or WrenchStamped"
        )
    if not fields:
        return list(names), get
    unknown = sorted(set(fields) - set(names))
    if unknown:
        raise DataFileError(f"fields for a {kind.split('/')[-1]} topic are {', '.join(names)}; got {unknown}")
    keep = [names.index(field) for field in fields]
    return [names[i] for i in keep], lambda m: [get(m)[i] for i in keep]


def read_bag(path: str | Path, topic: str, fields: Sequence[str] | None = None) -> Any:
    """Read one topic of a ROS 1 or ROS 2 bag as a :class:`~segpromp.io.Recording`.

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file (ROS 1) or a ROS 2 bag folder (sqlite3 or MCAP), or its ``.mcap`` / ``.db3`` file.
    topic : str
        The topic to read.
    fields : sequence of str, optional
        JointState: any of ``position`` (default), ``velocity``, ``effort``. Other types:
        the columns to keep (default all).

    Returns
    -------
    Recording
        ``t`` (seconds), ``y``, ``columns`` (the names), ``gaps`` and ``dropped`` (repeated stamps).
    """
    require("rosbags", "ros", "Reading ROS bags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from .io import Recording

    path = Path(path)
    if not path.exists():
        raise DataFileError(f"bag {str(path)!r} does not exist")
    if path.is_file() and path.suffix.lower() in (".mcap", ".db3") and (path.parent / "metadata.yaml").is_file():
        path = path.parent  # a ROS 2 bag is read from its folder
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            connections = [c for c in reader.connections if c.topic == topic]
            if not connections:
                topics = sorted({c.topic for c in reader.connections})
                raise DataFileError(f"{str(path)!r} has no topic {topic!r}; its topics are {topics}")
            types = sorted({c.msgtype for c in connections})
            if len(types) > 1:
                raise DataFileError(f"topic {topic!r} carries several message types {types}")
            names: list[str] = []
            extract: Callable[[Any], list[float]] | None = None
            stamps, rows = [], []
            for connection, received, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype)
                if extract is None:
                    names, extract = _extractor(connection.msgtype, message, fields)
                header = getattr(message, "header", None)
                stamp = header.stamp.sec + 1e-9 * header.stamp.nanosec if header is not None else 0.0
                stamps.append(stamp if stamp > 0 else received * 1e-9)
                rows.append(extract(message))
    except DataFileError:
        raise
    except Exception as exc:  # rosbags raises its own reader errors for damaged or foreign files
        raise DataFileError(f"{str(path)!r} is not a readable ROS bag: {exc}") from exc
    if not rows:
        raise DataFileError(f"topic {topic!r} of {str(path)!r} has no messages")
    times = np.asarray(stamps, dtype=np.float64)
    values = np.asarray(rows, dtype=np.float64).reshape(len(rows), len(names))
    order = np.argsort(times, kind="stable")
    times, values = times[order], values[order]
    keep = np.concatenate([[True], np.diff(times) > 0])
    times, values = times[keep], values[keep]
    if times.size < 2:
        raise DataFileError(f"topic {topic!r} of {str(path)!r} has fewer than two distinct time stamps")
    if not np.all(np.isfinite(values)):
        raise DataFileError(f"topic {topic!r} of {str(path)!r} contains NaN or infinite values")
    steps = np.diff(times)
    long = np.flatnonzero(steps > 5.0 * np.median(steps))
    gaps = [(float(times[i]), float(times[i + 1])) for i in long]
    return Recording(values, times, names, gaps=gaps, dropped=int(np.count_nonzero(~keep)))
