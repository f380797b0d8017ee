"""core.tf.Buffer against tf2 BufferCore semantics (ros2/geometry2 rolling, buffer_core.cpp,
cache.cpp, static_cache.cpp) and the transform math helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.messages import (
    Header,
    Point,
    Pose,
    Quaternion,
    Time,
    Transform,
    TransformStamped,
    Vector3,
    Duration,
)
from core.tf import (
    BackwardExtrapolationException,
    Buffer,
    ConnectivityException,
    ExtrapolationException,
    ForwardExtrapolationException,
    InvalidArgumentException,
    LookupException,
    NoDataForExtrapolationException,
    TransformException,
)
from core.tf import transforms as tfm


def ts(parent: str, child: str, t: float = 0.0, x: float = 0.0, y: float = 0.0, z: float = 0.0,
       yaw: float = 0.0, q: Quaternion | None = None) -> TransformStamped:
    return TransformStamped(
        header=Header(stamp=Time.from_seconds(t), frame_id=parent),
        child_frame_id=child,
        transform=Transform(translation=Vector3(x, y, z),
                            rotation=q if q is not None else Quaternion.from_yaw(yaw)),
    )


def matrix(msg: TransformStamped) -> np.ndarray:
    return tfm.transform_to_matrix(msg.transform)


def assert_tf(msg: TransformStamped, x: float, y: float, z: float, yaw: float,
              tol: float = 1e-9) -> None:
    tr = msg.transform.translation
    assert (tr.x, tr.y, tr.z) == pytest.approx((x, y, z), abs=tol)
    assert msg.transform.rotation.yaw() == pytest.approx(yaw, abs=tol)


@pytest.fixture
def robot() -> Buffer:
    """map → odom → base_link → laser; odom→base_link at 1..3 s, map→odom at 1 and 2 s."""
    b = Buffer()
    b.set_transform(ts("map", "odom", 1.0, x=1.0, yaw=0.0), "amcl")
    b.set_transform(ts("map", "odom", 2.0, x=1.0, yaw=0.2), "amcl")
    for k, t in enumerate((1.0, 2.0, 3.0)):
        b.set_transform(ts("odom", "base_link", t, x=float(k), y=0.5 * k, yaw=0.1 * k), "ekf")
    b.set_transform_static(ts("base_link", "laser", 0.0, x=0.12, z=0.30), "rsp")
    return b


# --- direction, chains and trees -----------------------------------------------------------


def test_parent_lookup_returns_published_transform(robot):
    out = robot.lookup_transform("odom", "base_link", Time.from_seconds(2.0))
    assert out.header.frame_id == "odom" and out.child_frame_id == "base_link"
    assert out.header.stamp == Time(sec=2)
    assert_tf(out, 1.0, 0.5, 0.0, 0.1)


def test_inverse_lookup_is_matrix_inverse(robot):
    fwd = robot.lookup_transform("odom", "base_link", Time.from_seconds(2.0))
    inv = robot.lookup_transform("base_link", "odom", Time.from_seconds(2.0))
    assert inv.header.frame_id == "base_link" and inv.child_frame_id == "odom"
    np.testing.assert_allclose(matrix(inv), np.linalg.inv(matrix(fwd)), atol=1e-12)


def test_chain_composes_like_matrices(robot):
    t = Time.from_seconds(2.0)
    out = robot.lookup_transform("map", "laser", t)
    expected = (matrix(robot.lookup_transform("map", "odom", t))
                @ matrix(robot.lookup_transform("odom", "base_link", t))
                @ matrix(robot.lookup_transform("base_link", "laser", t)))
    np.testing.assert_allclose(matrix(out), expected, atol=1e-12)
    # the result maps laser points into map: laser origin lands at the laser's map position
    p = tfm.do_transform_point(Point(), out)
    assert (p.x, p.y, p.z) == pytest.approx(tuple(expected[:3, 3]))


def test_v_shaped_tree_siblings():
    b = Buffer()
    b.set_transform(ts("base", "left", 1.0, y=0.2, yaw=math.pi / 2))
    b.set_transform(ts("base", "right", 1.0, y=-0.2))
    out = b.lookup_transform("left", "right", Time(sec=1))
    # right's origin (0, -0.2) in base is 0.4 m behind left along base y; left's x axis is base y
    assert_tf(out, -0.4, 0.0, 0.0, -math.pi / 2)
    np.testing.assert_allclose(
        matrix(out), np.linalg.inv(matrix(b.lookup_transform("base", "left", Time(sec=1))))
        @ matrix(b.lookup_transform("base", "right", Time(sec=1))), atol=1e-12)


def test_y_shaped_tree_deep_branches():
    b = Buffer()
    b.set_transform(ts("root", "trunk", 1.0, z=1.0))
    b.set_transform(ts("trunk", "a1", 1.0, x=1.0, yaw=0.3))
    b.set_transform(ts("a1", "a2", 1.0, x=0.5))
    b.set_transform(ts("trunk", "b1", 1.0, y=1.0, yaw=-0.7))
    b.set_transform(ts("b1", "b2", 1.0, x=0.25, yaw=0.1))
    out = b.lookup_transform("a2", "b2", Time(sec=1))
    t = Time(sec=1)
    up_a = matrix(b.lookup_transform("root", "a2", t))
    up_b = matrix(b.lookup_transform("root", "b2", t))
    np.testing.assert_allclose(matrix(out), np.linalg.inv(up_a) @ up_b, atol=1e-12)
    assert out.transform.rotation.yaw() == pytest.approx(-0.7 + 0.1 - 0.3)


def test_target_below_source_shortcut(robot):
    # source (odom) is an ancestor of target (laser)
    out = robot.lookup_transform("laser", "odom", Time.from_seconds(1.0))
    np.testing.assert_allclose(
        matrix(out), np.linalg.inv(matrix(robot.lookup_transform("odom", "laser",
                                                                 Time.from_seconds(1.0)))),
        atol=1e-12)


def test_identity_same_frame_even_unknown():
    b = Buffer()
    out = b.lookup_transform("nowhere", "nowhere", Time(sec=5))
    assert out.header.stamp == Time(sec=5)
    assert_tf(out, 0, 0, 0, 0)
    assert b.can_transform("nowhere", "nowhere", Time())


def test_identity_time_zero_gives_frame_latest_stamp(robot):
    out = robot.lookup_transform("base_link", "base_link", Time())
    assert out.header.stamp == Time(sec=3)


# --- time zero, interpolation ----------------------------------------------------------------


def test_time_zero_is_latest_common_time(robot):
    # odom→base_link newest 3 s, map→odom newest 2 s, base_link→laser static: common 2 s
    out = robot.lookup_transform("map", "laser", Time())
    assert out.header.stamp == Time(sec=2)
    np.testing.assert_allclose(matrix(out), matrix(robot.lookup_transform(
        "map", "laser", Time(sec=2))), atol=1e-12)
    assert robot.get_latest_common_time("map", "base_link") == Time(sec=2)
    assert robot.lookup_transform("odom", "laser", Time()).header.stamp == Time(sec=3)


def test_time_zero_static_only_chain_has_stamp_zero(robot):
    out = robot.lookup_transform("laser", "base_link", Time())
    assert out.header.stamp == Time()
    assert_tf(out, -0.12, 0.0, -0.30, 0.0)


def test_translation_interpolation(robot):
    out = robot.lookup_transform("odom", "base_link", Time.from_seconds(1.25))
    assert out.header.stamp == Time.from_seconds(1.25)
    tr = out.transform.translation
    assert (tr.x, tr.y) == pytest.approx((0.25, 0.125), abs=1e-12)


def test_rotation_slerp_numerically():
    b = Buffer()
    b.set_transform(ts("a", "b", 0.0 + 1.0, yaw=0.0))
    b.set_transform(ts("a", "b", 2.0, yaw=1.5))
    for frac in (0.1, 0.3, 0.5, 0.9):
        out = b.lookup_transform("a", "b", Time.from_seconds(1.0 + frac))
        assert out.transform.rotation.yaw() == pytest.approx(1.5 * frac, abs=1e-12)
        q = out.transform.rotation
        assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0, abs=1e-12)


def test_slerp_takes_the_short_way():
    b = Buffer()
    b.set_transform(ts("a", "b", 1.0, yaw=math.radians(170)))
    # −170° given as the negated quaternion of +190°: slerp must still go through 180°
    q = Quaternion.from_yaw(math.radians(190))
    b.set_transform(ts("a", "b", 2.0, q=q))
    out = b.lookup_transform("a", "b", Time.from_seconds(1.5))
    assert abs(out.transform.rotation.yaw()) == pytest.approx(math.pi, abs=1e-9)


def test_slerp_helper_matches_axis_angle():
    q0 = tfm.quat_from_axis_angle((1.0, 2.0, 0.5), 0.2)
    q1 = tfm.quat_from_axis_angle((1.0, 2.0, 0.5), 1.4)
    mid = tfm.slerp(q0, q1, 0.25)
    assert tfm.quat_angle(mid, tfm.quat_from_axis_angle((1.0, 2.0, 0.5), 0.5)) < 1e-12
    assert tfm.quat_angle(tfm.slerp(q0, q0, 0.7), q0) < 1e-7


def test_exact_stamp_returns_sample(robot):
    assert_tf(robot.lookup_transform("odom", "base_link", Time(sec=3)), 2.0, 1.0, 0.0, 0.2)
    assert_tf(robot.lookup_transform("odom", "base_link", Time(sec=1)), 0.0, 0.0, 0.0, 0.0)


def test_out_of_order_inserts_are_sorted():
    b = Buffer()
    for t in (3.0, 1.0, 2.0):
        b.set_transform(ts("a", "b", t, x=t))
    assert b.lookup_transform("a", "b", Time.from_seconds(1.5)).transform.translation.x == \
        pytest.approx(1.5)
    assert b.frames()["b"].oldest_transform == Time(sec=1)


def test_parent_change_between_samples_uses_older():
    b = Buffer()
    b.set_transform(ts("p1", "c", 1.0, x=1.0))
    b.set_transform(ts("p2", "c", 2.0, x=5.0))
    b.set_transform(ts("p1", "p2", 1.5))  # makes p2 reachable
    out = b.lookup_transform("p1", "c", Time.from_seconds(1.5))
    assert out.transform.translation.x == pytest.approx(1.0)


# --- errors ------------------------------------------------------------------------------------


def test_forward_extrapolation_message(robot):
    b = Buffer()
    b.set_transform(ts("odom", "base_link", 1.0))
    b.set_transform(ts("odom", "base_link", 3.0))
    with pytest.raises(ForwardExtrapolationException) as err:
        b.lookup_transform("odom", "base_link", Time.from_seconds(3.5))
    assert str(err.value) == (
        "Lookup would require extrapolation into the future.  Requested time 3.500000 but the "
        "latest data is at time 3.000000, when looking up transform from frame [base_link] to "
        "frame [odom]")
    # tf2 quirk, kept on purpose: when the source side fails, the walk from the target still
    # gathers the target's own link (map→odom, newest 2 s) and reports that error instead.
    with pytest.raises(ForwardExtrapolationException, match="latest data is at time 2.000000"):
        robot.lookup_transform("odom", "base_link", Time.from_seconds(3.5))


def test_backward_extrapolation_message(robot):
    with pytest.raises(BackwardExtrapolationException) as err:
        robot.lookup_transform("map", "base_link", Time.from_seconds(0.5))
    assert str(err.value).startswith(
        "Lookup would require extrapolation into the past.  Requested time 0.500000 but the "
        "earliest data is at time 1.000000, when looking up transform from frame [base_link] "
        "to frame [map]")


def test_no_data_single_sample_message():
    b = Buffer()
    b.set_transform(ts("a", "b", 1.0))
    with pytest.raises(NoDataForExtrapolationException) as err:
        b.lookup_transform("a", "b", Time(sec=2))
    assert str(err.value) == (
        "Lookup would require extrapolation at time 2.000000, but only time 1.000000 is in the "
        "buffer, when looking up transform from frame [b] to frame [a]")
    assert isinstance(err.value, ExtrapolationException)
    assert isinstance(err.value, TransformException)


def test_target_side_extrapolation_names_both_frames(robot):
    # the failing link is on the target's side of the tree
    with pytest.raises(ForwardExtrapolationException, match=r"frame \[laser\] to frame \[map\]"):
        robot.lookup_transform("map", "laser", Time.from_seconds(2.5))
    b = Buffer()
    b.set_transform(ts("root", "x", 1.0))
    b.set_transform(ts("root", "x", 2.0))
    b.set_transform_static(ts("root", "y"))
    with pytest.raises(BackwardExtrapolationException,
                       match=r"frame \[y\] to frame \[x\]$"):
        b.lookup_transform("x", "y", Time.from_seconds(0.5))


def test_unknown_frame_lookup_exception(robot):
    with pytest.raises(LookupException) as err:
        robot.lookup_transform("base_link", "camera", Time())
    assert str(err.value) == (
        '"camera" passed to lookupTransform argument source_frame does not exist. ')
    with pytest.raises(LookupException, match="argument target_frame does not exist"):
        robot.lookup_transform("camera", "base_link", Time())


def test_invalid_argument_messages(robot):
    with pytest.raises(InvalidArgumentException) as err:
        robot.lookup_transform("", "base_link", Time())
    assert str(err.value) == ('Invalid argument "" passed to lookupTransform argument '
                              'target_frame - in tf2 frame_ids cannot be empty')
    with pytest.raises(InvalidArgumentException) as err:
        robot.lookup_transform("map", "/base_link", Time())
    assert str(err.value) == ('Invalid argument "/base_link" passed to lookupTransform argument '
                              "source_frame - in tf2 frame_ids cannot start with a '/'")


def test_connectivity_exception_message():
    b = Buffer()
    b.set_transform(ts("a", "b", 1.0))
    b.set_transform(ts("c", "d", 1.0))
    with pytest.raises(ConnectivityException) as err:
        b.lookup_transform("b", "d", Time(sec=1))
    assert str(err.value) == (
        "Could not find a connection between 'b' and 'd' because they are not part of the same "
        "tree.Tf has two or more unconnected trees.")
    with pytest.raises(ConnectivityException):  # time zero path (getLatestCommonTime)
        b.lookup_transform("b", "d", Time())


def test_can_transform_never_raises_and_explains(robot):
    assert robot.can_transform("map", "laser", Time.from_seconds(1.5))
    assert robot.can_transform("map", "laser", Time())
    assert not robot.can_transform("map", "laser", Time.from_seconds(9.0))
    ok, msg = robot.can_transform("map", "laser", Time.from_seconds(9.0), return_debug_tuple=True)
    assert not ok and msg.startswith("Lookup would require extrapolation into the future.")
    ok, msg = robot.can_transform("map", "camera", Time(), return_debug_tuple=True)
    assert (ok, msg) == (False, 'Invalid frame ID "camera" passed to canTransform argument '
                                'source_frame - frame does not exist')
    ok, msg = robot.can_transform("", "laser", Time(), return_debug_tuple=True)
    assert not ok and msg.endswith("in tf2 frame_ids cannot be empty")


def test_loop_detection():
    b = Buffer()
    b.set_transform(ts("a", "b", 1.0))
    b.set_transform(ts("b", "c", 1.0))
    b.set_transform(ts("c", "a", 1.0))  # closes the loop a → b → c → a
    b.set_transform(ts("x", "y", 1.0))
    for time in (Time(sec=1), Time()):
        with pytest.raises(LookupException) as err:
            b.lookup_transform("y", "a", time)
        assert str(err.value).startswith("The tf tree is invalid because it contains a loop.\n")
        assert "Frame a exists with parent c." in str(err.value)
    assert not b.can_transform("y", "a", Time(sec=1))


# --- static, cache, clear, insert validation --------------------------------------------------


def test_static_valid_at_all_times_with_query_stamp(robot):
    for sec in (0, 5, 1000):
        out = robot.lookup_transform("base_link", "laser", Time(sec=sec, nanosec=7))
        assert out.header.stamp == Time(sec=sec, nanosec=7)
        assert_tf(out, 0.12, 0.0, 0.30, 0.0)


def test_static_redeclared_dynamic_replaces_cache():
    b = Buffer()
    b.set_transform_static(ts("a", "b", 0.0, x=1.0))
    assert b.frames()["b"].is_static
    b.set_transform(ts("a", "b", 5.0, x=2.0))
    info = b.frames()["b"]
    assert not info.is_static and info.num_samples == 1
    with pytest.raises(NoDataForExtrapolationException):
        b.lookup_transform("a", "b", Time(sec=1))
    b.set_transform_static(ts("a", "b", 0.0, x=3.0))
    assert b.lookup_transform("a", "b", Time(sec=1)).transform.translation.x == 3.0


def test_cache_expiry_and_old_data_refused():
    b = Buffer()
    for sec in range(0, 13):  # 0..12 s, default 10 s window
        assert b.set_transform(ts("odom", "base_link", float(sec), x=float(sec)))
    info = b.frames()["base_link"]
    # pruning runs before each insert against the newest stamp then held (11 s): keeps 1..12
    assert info.oldest_transform == Time(sec=1)
    assert info.most_recent_transform == Time(sec=12)
    with pytest.raises(BackwardExtrapolationException, match="earliest data is at time 1.000000"):
        b.lookup_transform("odom", "base_link", Time.from_seconds(0.5))
    assert not b.set_transform(ts("odom", "base_link", 1.5), "ekf")  # 1.5 < 12 − 10
    assert b.last_error.startswith(
        "TF_OLD_DATA ignoring data from the past for frame base_link at time 1.500000 according "
        "to authority ekf")
    assert b.set_transform(ts("odom", "base_link", 2.5))  # inside the window: accepted


def test_custom_cache_time():
    b = Buffer(cache_time=Duration(sec=1))
    assert Buffer(cache_time_ns=2_000_000_000).cache_time_ns == 2_000_000_000
    for k in range(6):
        b.set_transform(ts("a", "b", 0.5 * k))
    assert b.frames()["b"].oldest_transform == Time.from_seconds(1.0)
    with pytest.raises(ValueError):
        Buffer(cache_time_ns=0)


def test_clear_keeps_static_only(robot):
    robot.clear()
    assert robot.can_transform("base_link", "laser", Time(sec=3))
    with pytest.raises(NoDataForExtrapolationException) as err:
        robot.lookup_transform("odom", "base_link", Time(sec=2))
    assert str(err.value).startswith(
        "Lookup would require extrapolation at time 2.000000, but only time 0.000000 is in the "
        "buffer")
    assert set(robot.frames()) == {"laser"}
    robot.set_transform(ts("odom", "base_link", 4.0))
    assert robot.can_transform("odom", "laser", Time(sec=4))


@pytest.mark.parametrize("bad, code", [
    (ts("base_link", "base_link", 1.0), "TF_SELF_TRANSFORM"),
    (ts("odom", "", 1.0), "TF_NO_CHILD_FRAME_ID"),
    (ts("", "base_link", 1.0), "TF_NO_FRAME_ID"),
    (ts("odom", "base_link", 1.0, x=float("nan")), "TF_NAN_INPUT"),
    (ts("odom", "base_link", 1.0, q=Quaternion(0.0, 0.0, 0.0, 1.02)),
     "TF_DENORMALIZED_QUATERNION"),
    (ts("odom", "base_link", 1.0, q=Quaternion(0.0, 0.0, 0.0, 0.0)),
     "TF_DENORMALIZED_QUATERNION"),
    (ts("/odom", "odom", 1.0), "TF_SELF_TRANSFORM"),  # the slash is stripped first
])
def test_rejected_inputs(bad, code, caplog):
    b = Buffer()
    with caplog.at_level("ERROR", logger="tf2"):
        assert b.set_transform(bad, "tester") is False
    assert b.last_error.startswith(code)
    assert code in caplog.text
    assert b.all_frame_names() == []


def test_rejection_message_text():
    b = Buffer()
    b.set_transform(ts("odom", "base_link", 1.0, q=Quaternion(0.0, 0.0, 0.0, 2.0)), "ekf")
    assert b.last_error == (
        'TF_DENORMALIZED_QUATERNION: Ignoring transform for child_frame_id "base_link" from '
        'authority "ekf" because of an invalid quaternion in the transform '
        '(0.000000 0.000000 0.000000 2.000000)')


def test_slightly_unnormalised_quaternion_accepted():
    b = Buffer()  # |q|² − 1 = 0.008 < 0.01: tf2 accepts it
    assert b.set_transform(ts("a", "b", 1.0, q=Quaternion(0.0, 0.0, 0.0, math.sqrt(1.008))))


def test_leading_slash_stripped_on_insert():
    b = Buffer()
    assert b.set_transform(ts("/odom", "/base_link", 1.0, x=2.0))
    assert b.all_frame_names() == ["base_link", "odom"]
    assert b.lookup_transform("odom", "base_link", Time(sec=1)).transform.translation.x == 2.0


def test_duplicates_suppressed_equal_stamps_kept():
    b = Buffer()
    b.set_transform(ts("a", "b", 1.0, x=1.0))
    b.set_transform(ts("a", "b", 1.0, x=1.0))
    assert b.frames()["b"].num_samples == 1
    b.set_transform(ts("a", "b", 1.0, x=2.0))
    assert b.frames()["b"].num_samples == 2
    # the one inserted last is the newest at that stamp (tf2 inserts before equal stamps)
    assert b.lookup_transform("a", "b", Time()).transform.translation.x == 2.0


# --- introspection ------------------------------------------------------------------------------


def test_frames_description(robot):
    frames = robot.frames()
    assert list(frames) == ["odom", "base_link", "laser"]
    odom = frames["base_link"]
    assert (odom.parent, odom.broadcaster, odom.is_static) == ("odom", "ekf", False)
    assert odom.most_recent_transform == Time(sec=3) and odom.oldest_transform == Time(sec=1)
    assert odom.rate == pytest.approx(1.5)  # tf2: 3 samples over 2 s
    assert odom.buffer_length == pytest.approx(2.0)
    laser = frames["laser"]
    assert laser.is_static and laser.parent == "base_link" and laser.broadcaster == "rsp"
    assert laser.rate == pytest.approx(10000.0)  # one sample over tf2's 100 µs floor


def test_all_frames_as_yaml_text():
    b = Buffer()
    assert b.all_frames_as_yaml() == "[]"
    b.set_transform(ts("map", "odom", 1.0), "amcl")
    b.set_transform(ts("map", "odom", 1.5), "amcl")
    expected = ("odom: \n  parent: 'map'\n  broadcaster: 'amcl'\n  rate: 4.000\n"
                "  most_recent_transform: 1.500000\n  oldest_transform: 1.000000\n"
                "  buffer_length: 0.500\n")
    assert b.all_frames_as_yaml() == expected
    with_delay = b.all_frames_as_yaml(Time(sec=2))
    assert "  transform_delay: 0.500\n  buffer_length: 0.500\n" in with_delay


def test_all_frames_as_string(robot):
    assert robot.all_frames_as_string() == (
        "Frame odom exists with parent map.\n"
        "Frame base_link exists with parent odom.\n"
        "Frame laser exists with parent base_link.\n")
    assert robot.all_frame_names() == ["odom", "map", "base_link", "laser"]


def test_lookup_transform_full_time_travel():
    b = Buffer()
    b.set_transform(ts("odom", "base_link", 1.0, x=0.0))
    b.set_transform(ts("odom", "base_link", 2.0, x=1.0))
    # where was the robot at 1 s, seen from the robot at 2 s (odom fixed)?
    out = b.lookup_transform_full("base_link", Time(sec=2), "base_link", Time(sec=1), "odom")
    assert_tf(out, -1.0, 0.0, 0.0, 0.0)
    assert out.header.stamp == Time(sec=2)


# --- message-level math helpers -----------------------------------------------------------------


def test_compose_invert_and_matrices_round_trip():
    a = ts("map", "odom", 1.0, x=1.0, y=2.0, yaw=0.5)
    c = ts("odom", "base_link", 2.0, x=-0.3, z=0.1, q=Quaternion.from_rpy(0.1, -0.2, 1.0))
    ac = tfm.compose_transforms(a, c)
    assert (ac.header.frame_id, ac.child_frame_id, ac.header.stamp) == ("map", "base_link",
                                                                         Time(sec=1))
    np.testing.assert_allclose(matrix(ac), matrix(a) @ matrix(c), atol=1e-12)
    inv = tfm.invert_transform(ac)
    np.testing.assert_allclose(matrix(inv) @ matrix(ac), np.eye(4), atol=1e-12)
    back = tfm.matrix_to_transform(matrix(ac))
    np.testing.assert_allclose(tfm.transform_to_matrix(back), matrix(ac), atol=1e-12)
    with pytest.raises(ValueError, match="child_frame_id 'odom'"):
        tfm.compose_transforms(a, a)


def test_do_transform_pose():
    t = ts("map", "base_link", 1.0, x=1.0, y=1.0, yaw=math.pi / 2)
    pose = Pose(position=Point(x=1.0), orientation=Quaternion.from_yaw(0.25))
    out = tfm.do_transform_pose(pose, t)
    assert (out.position.x, out.position.y) == pytest.approx((1.0, 2.0))
    assert out.orientation.yaw() == pytest.approx(math.pi / 2 + 0.25)


def test_lookups_are_fast(robot):
    """Hundreds of lookups per simulated second must be cheap (loose bound, not a benchmark)."""
    import time as _time  # measuring the test itself, not core logic

    t = Time.from_seconds(1.7)
    start = _time.perf_counter()
    for _ in range(2000):
        robot.lookup_transform("map", "laser", t)
    assert (_time.perf_counter() - start) / 2000 < 500e-6
