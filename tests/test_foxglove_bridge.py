"""The live Foxglove bridge (app/foxglove_bridge.py): a WebSocket client speaking the Foxglove
protocol (subprotocol foxglove.sdk.v1, the one foxglove-sdk 0.30 accepts) gets the channel list
in ROS 2 types and CDR messages that decode (mcap-ros2-support) to the session's own."""

from __future__ import annotations

import json
import struct

import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.sync.client import connect

from app.foxglove_bridge import FoxgloveBridge
from app.sim_loop import SimLoop
from core.session import Session

SUBPROTOCOL = "foxglove.sdk.v1"


@pytest.fixture
def bridge():
    b = FoxgloveBridge(port=0)
    yield b
    b.stop()


def _drain(ws, bridge, session, seconds=0.3, want=lambda m: False):
    """Step the session, publish, and collect what the server sends until ``want``."""
    texts, binaries = [], []
    for _ in range(40):
        session.run(0.05)
        bridge.after_step(session)
        try:
            while True:
                m = ws.recv(timeout=0.05)
                (binaries if isinstance(m, bytes) else texts).append(m)
        except TimeoutError:
            pass
        if want((texts, binaries)):
            break
    return [json.loads(t) for t in texts], binaries


def _channels(texts):
    return {c["topic"]: c for t in texts if t["op"] == "advertise" for c in t["channels"]}


def test_client_gets_channel_list_and_decodable_messages(bridge):
    assert bridge.host == "127.0.0.1" and bridge.url.startswith("ws://127.0.0.1:")
    session = Session()
    bridge.after_step(session)
    with connect(bridge.url, subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        texts, _ = _drain(ws, bridge, session, want=lambda tb: "/scan" in _channels(
            [json.loads(t) for t in tb[0]]))
        info = next(t for t in texts if t["op"] == "serverInfo")
        assert info["name"] == "navlab" and "time" in info["capabilities"]
        channels = _channels(texts)
        for topic, type_name in {"/scan": "sensor_msgs/msg/LaserScan",
                                 "/tf": "tf2_msgs/msg/TFMessage",
                                 "/tf_static": "tf2_msgs/msg/TFMessage",
                                 "/map": "nav_msgs/msg/OccupancyGrid",
                                 "/ground_truth": "nav_msgs/msg/Odometry"}.items():
            assert channels[topic]["schemaName"] == type_name
            assert channels[topic]["schemaEncoding"] == "ros2msg"
            assert channels[topic]["encoding"] == "cdr"
        scan_ch, static_ch = channels["/scan"], channels["/tf_static"]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": scan_ch["id"]}, {"id": 8, "channelId": static_ch["id"]}]}))
        seen: dict[int, list] = {7: [], 8: []}

        def enough(tb):
            for m in tb[1]:
                if m[0] == 1:
                    sub, log_time = struct.unpack_from("<IQ", m, 1)
                    seen.setdefault(sub, []).append((log_time, m[13:]))
            tb[1].clear()
            return len(seen[7]) >= 3 and seen[8]
        _drain(ws, bridge, session, want=enough)
    factory = DecoderFactory()

    def decoder(channel):
        return factory.decoder_for("cdr", Schema(id=channel["id"], name=channel["schemaName"],
                                                 encoding="ros2msg",
                                                 data=channel["schema"].encode()))
    log_time, payload = seen[7][-1]
    scan = decoder(scan_ch)(payload)
    assert scan.header.frame_id == "laser" and len(scan.ranges) == len(session.latest("/scan").ranges)
    assert log_time == scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec
    assert log_time <= session.clock.now_ns  # simulated time, not the wall clock
    # /tf_static was published long before the subscription: the bridge sent it again
    static = decoder(static_ch)(seen[8][0][1])
    assert {t.child_frame_id for t in static.transforms} >= {"base_link", "laser"}


def test_bridge_follows_a_reset_and_is_fed_by_the_sim_loop(bridge):
    session = Session()
    loop = SimLoop(session, speed=0.0)
    bridge.attach(session)
    loop.after_steps.append(bridge.after_step)
    loop.request_step(0.2)
    loop.iterate(0.0)
    first = bridge.recorder.stats.messages["/scan"]
    assert first >= 2
    session.reset()
    loop.iterate(0.1)  # the bridge finds the new topics after the batch (a reset mid-batch
    loop.request_step(0.2)  # loses the rest of that batch, at most STEP_BUDGET_S of wall time)
    loop.iterate(0.2)
    assert bridge.recorder.session is session
    assert bridge.recorder.stats.messages["/scan"] >= first + 2
    assert bridge.recorder.stats.messages["/tf_static"] == 2  # latched again after the reset
    assert not bridge.sink.queue  # all handed to the SDK


def test_bad_port_is_refused():
    with pytest.raises(ValueError, match="port"):
        FoxgloveBridge(port=70000)
