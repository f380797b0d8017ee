"""navlab's message dataclasses (core.messages) as ROS 2 types: CDR bytes and .msg schemas.

The ROS 2 interface definitions (std_msgs, geometry_msgs, nav_msgs, sensor_msgs, tf2_msgs,
builtin_interfaces) come from rosbags' type store for ROS 2 Jazzy; nav2_msgs, which it does not
carry, are registered here from their .msg text (nav2_msgs on Jazzy: ``Particle``,
``ParticleCloud``, ``BehaviorTreeStatusChange`` with its ``uid``, ``BehaviorTreeLog``). rosbags
serializes CDR (little endian, with the 4-byte encapsulation header ROS 2 writes) and generates
the concatenated ``ros2msg`` schema text that MCAP readers and Foxglove expect.

Our dataclasses mirror the ROS fields, so one converter per type, built once from the type
store's field list, copies a dataclass into rosbags' class (primitive arrays become numpy
arrays). ``/particle_cloud`` has its own path: its particles live in numpy arrays (see
core.estimation.amcl.messages) and go into the CDR body in one block.

    codec = Ros2Codec()
    name = codec.type_name(msg)          # 'sensor_msgs/msg/LaserScan'
    data = codec.encode(msg, name)       # bytes, CDR
    text = codec.schema_text(name)       # the ros2msg schema
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

# nav2_msgs (Jazzy) as their .msg files define them; rosbags parses these.
NAV2_MSGS = {
    "nav2_msgs/msg/Particle": "geometry_msgs/Pose pose\nfloat64 weight\n",
    "nav2_msgs/msg/ParticleCloud": "std_msgs/Header header\nnav2_msgs/Particle[] particles\n",
    "nav2_msgs/msg/BehaviorTreeStatusChange": (
        "builtin_interfaces/Time timestamp\nstring node_name\nuint16 uid\n"
        "string previous_status\nstring current_status\n"),
    "nav2_msgs/msg/BehaviorTreeLog": (
        "builtin_interfaces/Time timestamp\nnav2_msgs/BehaviorTreeStatusChange[] event_log\n"),
}

# Our dataclass names -> ROS 2 types (the class name is the ROS name, the package is implied).
CLASS_TO_TYPE = {
    "TFMessage": "tf2_msgs/msg/TFMessage",
    "LaserScan": "sensor_msgs/msg/LaserScan",
    "JointState": "sensor_msgs/msg/JointState",
    "Imu": "sensor_msgs/msg/Imu",
    "BatteryState": "sensor_msgs/msg/BatteryState",
    "Odometry": "nav_msgs/msg/Odometry",
    "OccupancyGrid": "nav_msgs/msg/OccupancyGrid",
    "Path": "nav_msgs/msg/Path",
    "PoseWithCovarianceStamped": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "PoseStamped": "geometry_msgs/msg/PoseStamped",
    "PoseArray": "geometry_msgs/msg/PoseArray",
    "PointStamped": "geometry_msgs/msg/PointStamped",
    "PolygonStamped": "geometry_msgs/msg/PolygonStamped",
    "Twist": "geometry_msgs/msg/Twist",
    "TwistStamped": "geometry_msgs/msg/TwistStamped",
    "AccelWithCovarianceStamped": "geometry_msgs/msg/AccelWithCovarianceStamped",
    "MarkerArray": "visualization_msgs/msg/MarkerArray",
    "ParticleCloud": "nav2_msgs/msg/ParticleCloud",
    "Bool": "std_msgs/msg/Bool",
    "Float32": "std_msgs/msg/Float32",
    "UInt32": "std_msgs/msg/UInt32",
    "String": "std_msgs/msg/String",
}

_NUMPY_DTYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}
_INTS = {"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}


class Ros2TypeError(ValueError):
    """A message navlab cannot map onto a ROS 2 type (names the topic or the field)."""


class Ros2Codec:
    """Converts navlab messages to ROS 2 CDR with rosbags; caches one converter per type."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_JAZZY)
        types: dict = {}
        for name, text in NAV2_MSGS.items():
            types.update(get_types_from_msg(text, name))
        self.store.register(types)
        self._converters: dict[str, Callable[[Any], Any]] = {}
        self._schemas: dict[str, str] = {}
        self._cloud_prefix: dict[tuple[int, int, str], bytes] = {}
        self._type_names: dict[type, str] = {}

    # --- public -----------------------------------------------------------------------------

    def type_name(self, msg: Any) -> str:
        """The ROS 2 type of one of our messages (or of one of rosbags' classes; a str is a
        std_msgs/String)."""
        cls = type(msg)
        name = self._type_names.get(cls)
        if name is None:
            name = self._type_names[cls] = _type_of(cls)
        return name

    def schema_text(self, type_name: str) -> str:
        """The ``ros2msg`` schema: the type's .msg text, then each dependency after a
        ``====`` line and ``MSG: pkg/Name`` (what rosbag2's MCAP writer stores)."""
        text = self._schemas.get(type_name)
        if text is None:
            text = self._schemas[type_name] = self.store.generate_msgdef(type_name, ros_version=2)[0]
        return text

    def encode(self, msg: Any, type_name: str) -> bytes:
        """CDR bytes of ``msg`` as ``type_name``."""
        if type_name == "nav2_msgs/msg/ParticleCloud" and hasattr(msg, "poses_array"):
            return self._encode_particle_cloud(msg)
        if type_name == "std_msgs/msg/String" and isinstance(msg, str):
            msg = _Data(msg)
        ros = self.converter(type_name)(msg)
        return bytes(self.store.serialize_cdr(ros, type_name))

    def decode(self, data: bytes, type_name: str) -> Any:
        """rosbags' message object back from CDR (for tests and the replay page)."""
        return self.store.deserialize_cdr(data, type_name)

    def converter(self, type_name: str) -> Callable[[Any], Any]:
        conv = self._converters.get(type_name)
        if conv is None:
            conv = self._build_converter(type_name)
        return conv

    # --- converters -----------------------------------------------------------------------
    # rosbags' serializer reads fields by attribute, so our dataclasses pass as they are where
    # their fields already have the right Python types; only primitive arrays (numpy there,
    # lists here) need a copy of the message around them, built field by field.

    def _build_converter(self, type_name: str) -> Callable[[Any], Any]:
        conv = self._field_parts(type_name)
        return conv if conv is not None else _identity

    def _field_parts(self, type_name: str) -> Callable[[Any], Any] | None:
        """A converter for ``type_name``, or None when its messages pass unchanged."""
        if type_name in self._converters:
            conv = self._converters[type_name]
            return None if conv is _identity else conv
        try:
            _, fields = self.store.fielddefs[type_name]
        except KeyError:
            raise Ros2TypeError(f"{type_name}: not a known ROS 2 type") from None
        cls = self.store.types[type_name]
        parts = [(name, self._field_converter(type_name, name, desc), self._default(desc))
                 for name, desc in fields]
        if all(conv is None for _, conv, _ in parts):
            self._converters[type_name] = _identity
            return None

        def convert(msg: Any) -> Any:
            return cls(*[getattr(msg, name, default) if conv is None
                         else conv(getattr(msg, name, default)) for name, conv, default in parts])

        self._converters[type_name] = convert
        return convert

    def _field_converter(self, owner: str, field: str, desc: tuple) -> Callable[[Any], Any] | None:
        kind, detail = desc
        if kind == Nodetype.BASE:
            return None
        if kind == Nodetype.NAME:
            return self._field_parts(detail)
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (item_kind, item_detail), length = detail
            if item_kind == Nodetype.BASE and item_detail[0] in _NUMPY_DTYPES:
                dtype = _NUMPY_DTYPES[item_detail[0]]
                fixed = length if kind == Nodetype.ARRAY else 0

                def array(value: Any) -> np.ndarray:
                    out = (np.zeros(fixed, dtype) if value is None
                           else np.asarray(value, dtype=dtype).ravel())
                    if fixed and len(out) != fixed:
                        raise Ros2TypeError(f"{owner}.{field}: expected {fixed} values, "
                                            f"got {len(out)}")
                    return out
                return array
            if item_kind == Nodetype.BASE:  # string[]
                return lambda value: [str(v) for v in (value if value is not None else ())]
            item = self._field_converter(owner, field, (item_kind, item_detail))
            if item is None:
                return lambda value: list(value) if value is not None else []
            return lambda value: [item(v) for v in (value if value is not None else ())]
        raise Ros2TypeError(f"{owner}.{field}: unsupported field kind {kind}")

    def _default(self, desc: tuple) -> Any:
        """What a field our dataclass lacks is written as (ROS 2's defaults: zeros, empty
        strings and sequences, default-built messages)."""
        kind, detail = desc
        if kind == Nodetype.BASE:
            name = detail[0]
            return "" if name == "string" else False if name == "bool" else 0 if name in _INTS else 0.0
        if kind == Nodetype.NAME:
            _, fields = self.store.fielddefs[detail]
            return self.store.types[detail](*[self._default(d) for _, d in fields])
        (item_kind, item_detail), length = detail
        if kind == Nodetype.ARRAY:
            if item_kind == Nodetype.BASE and item_detail[0] in _NUMPY_DTYPES:
                return np.zeros(length, _NUMPY_DTYPES[item_detail[0]])
            return [self._default((item_kind, item_detail)) for _ in range(length)]
        if item_kind == Nodetype.BASE and item_detail[0] in _NUMPY_DTYPES:
            return np.zeros(0, _NUMPY_DTYPES[item_detail[0]])
        return []

    def make(self, type_name: str, **fields: Any) -> Any:
        """A message of rosbags' class for ``type_name`` (e.g. nav2_msgs/BehaviorTreeLog)."""
        return self.store.types[type_name](**fields)

    # --- the particle cloud -----------------------------------------------------------------

    def _encode_particle_cloud(self, msg: Any) -> bytes:
        """Header through rosbags (the cloud with no particles), then the particle count and
        every particle's pose and weight as float64s (the CDR layout of nav2_msgs/Particle:
        eight doubles, 8-aligned from the end of the encapsulation header)."""
        header = msg.header
        key = (int(header.stamp.sec), int(header.stamp.nanosec), header.frame_id)
        empty = self._cloud_prefix.get(key)
        if empty is None:
            cls = self.store.types["nav2_msgs/msg/ParticleCloud"]
            ros = cls(header=self.converter("std_msgs/msg/Header")(header), particles=[])
            empty = bytes(self.store.serialize_cdr(ros, "nav2_msgs/msg/ParticleCloud"))
            self._cloud_prefix = {key: empty}
        poses, weights = msg.poses_array(), msg.weights_array()
        n = len(poses)
        body = np.zeros((n, 8), dtype="<f8")
        body[:, 0], body[:, 1] = poses[:, 0], poses[:, 1]
        half = poses[:, 2] / 2.0
        body[:, 5], body[:, 6] = np.sin(half), np.cos(half)
        body[:, 7] = weights
        prefix = empty[:-4] + np.uint32(n).astype("<u4").tobytes()
        pad = (-(len(prefix) - 4)) % 8 if n else 0
        return prefix + b"\x00" * pad + body.tobytes()


def particle_cloud_arrays(data: bytes) -> tuple[str, int, np.ndarray, np.ndarray]:
    """A nav2_msgs/ParticleCloud's CDR bytes as (frame_id, stamp ns, (n, 3) x y yaw, (n,)
    weights), without building a message per particle. Raises Ros2TypeError on bytes that do
    not hold a little-endian cloud of the length they claim."""
    view = memoryview(data)
    if len(view) < 16 or bytes(view[:2]) != b"\x00\x01":
        raise Ros2TypeError("particle cloud: not little-endian CDR")
    sec, nanosec, length = np.frombuffer(view[4:16], "<i4").astype(np.int64)
    nanosec, length = int(nanosec) & 0xFFFFFFFF, int(length) & 0xFFFFFFFF
    end = 16 + length
    if length < 1 or end + 4 > len(view):
        raise Ros2TypeError("particle cloud: frame_id runs past the message")
    frame_id = bytes(view[16:end - 1]).decode("utf-8", "replace")
    pos = end + (-(end - 4)) % 4
    (n,) = np.frombuffer(view[pos:pos + 4], "<u4")
    pos += 4
    pos += (-(pos - 4)) % 8 if n else 0
    if pos + int(n) * 64 > len(view):
        raise Ros2TypeError(f"particle cloud: {int(n)} particles claimed, the bytes hold fewer")
    body = np.frombuffer(view[pos:pos + int(n) * 64], "<f8").reshape(-1, 8)
    yaw = 2.0 * np.arctan2(body[:, 5], body[:, 6])
    poses = np.column_stack([body[:, 0], body[:, 1], yaw])
    return frame_id, int(sec) * 1_000_000_000 + nanosec, poses, body[:, 7].copy()


class _Data:
    """A str as the ``data`` field of std_msgs/String."""

    __slots__ = ("data",)

    def __init__(self, data: str) -> None:
        self.data = data


def _type_of(cls: type) -> str:
    if issubclass(cls, str):
        return "std_msgs/msg/String"
    own = getattr(cls, "__msgtype__", None)  # one of rosbags' classes
    if isinstance(own, str):
        return own
    for base in cls.__mro__:
        name = CLASS_TO_TYPE.get(base.__name__)
        if name is not None:
            return name
    raise Ros2TypeError(f"no ROS 2 type for {cls.__name__}")


def _identity(msg: Any) -> Any:
    return msg


