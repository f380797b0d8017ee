"""Recordings: sessions written to MCAP in ROS 2 types (core.recording.recorder) and the
mapping of navlab's messages onto ROS 2 CDR (core.recording.ros2_types)."""

from core.recording.recorder import DEFAULT_TOPICS, Recorder, RecordingStats
from core.recording.ros2_types import Ros2Codec, Ros2TypeError

__all__ = ["DEFAULT_TOPICS", "Recorder", "RecordingStats", "Ros2Codec", "Ros2TypeError"]
