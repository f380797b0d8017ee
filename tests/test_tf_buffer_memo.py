"""Buffer.lookup_transform's memo: a remembered lookup gives what a fresh walk gives, and is
dropped as soon as any frame the walk read changes (a new sample, a pruned one, a root that
gets a parent, a dynamic frame turned static, clear())."""

from __future__ import annotations

import math
import random

import pytest

from core.messages import Header, Quaternion, Time, Transform, TransformStamped, Vector3
from core.tf import Buffer, ExtrapolationException, LookupException


def ts(parent: str, child: str, t: float, x: float = 0.0, y: float = 0.0,
       yaw: float = 0.0) -> TransformStamped:
    return TransformStamped(
        header=Header(stamp=Time.from_seconds(t), frame_id=parent), child_frame_id=child,
        transform=Transform(translation=Vector3(x, y, 0.0),
                            rotation=Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))))


def numbers(t: TransformStamped) -> tuple:
    tr, rot = t.transform.translation, t.transform.rotation
    return (t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id, t.child_frame_id,
            tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w)


def fresh(buffer: Buffer) -> Buffer:
    """A buffer with the same data and an empty memo."""
    copy = Buffer(cache_time_ns=buffer.cache_time_ns)
    copy._frames = buffer._frames
    return copy


def test_a_new_sample_on_the_chain_is_seen_at_once() -> None:
    b = Buffer()
    b.set_transform(ts("map", "odom", 1.0, x=1.0))
    b.set_transform(ts("odom", "base", 1.0, x=0.5))
    first = numbers(b.lookup_transform("map", "base", Time()))
    assert first[4] == pytest.approx(1.5)
    assert numbers(b.lookup_transform("map", "base", Time())) == first  # remembered
    b.set_transform(ts("odom", "base", 2.0, x=0.7))
    b.set_transform(ts("map", "odom", 2.0, x=2.0))
    again = numbers(b.lookup_transform("map", "base", Time()))
    assert again[0] == 2 and again[4] == pytest.approx(2.7)


def test_an_unrelated_frame_keeps_the_memo_and_the_answer() -> None:
    b = Buffer()
    b.set_transform(ts("odom", "base", 1.0, x=0.5))
    b.set_transform(ts("base", "laser", 0.0, x=0.1), is_static=True)
    key = ("odom", "base", 0)
    b.lookup_transform("odom", "base", Time())
    held = b._memo[key]
    b.set_transform(ts("base", "wheel", 1.0, yaw=0.3))  # not on the odom ← base chain
    assert numbers(b.lookup_transform("odom", "base", Time())) == numbers(
        fresh(b).lookup_transform("odom", "base", Time()))
    assert b._memo[key] is held


def test_a_root_that_gets_a_parent_changes_the_answer() -> None:
    b = Buffer()
    b.set_transform(ts("odom", "base", 1.0, x=0.5))
    with pytest.raises(LookupException):
        b.lookup_transform("map", "base", Time())
    assert b.lookup_transform("base", "odom", Time()).transform.translation.x == pytest.approx(-0.5)
    b.set_transform(ts("earth", "odom", 1.0, x=3.0))  # odom, a root, now has a parent
    assert b.lookup_transform("earth", "base", Time()).transform.translation.x == pytest.approx(3.5)
    assert b.lookup_transform("base", "odom", Time()).transform.translation.x == pytest.approx(-0.5)


def test_static_replacing_dynamic_and_clear_are_seen() -> None:
    b = Buffer()
    b.set_transform(ts("base", "laser", 1.0, x=0.1))
    assert b.lookup_transform("base", "laser", Time()).header.stamp.sec == 1
    b.set_transform(ts("base", "laser", 0.0, x=0.2), is_static=True)
    out = b.lookup_transform("base", "laser", Time())
    assert out.transform.translation.x == pytest.approx(0.2) and out.header.stamp.sec == 0
    b.set_transform(ts("odom", "base", 1.0))
    b.lookup_transform("odom", "laser", Time())
    b.clear()
    with pytest.raises(ExtrapolationException):
        b.lookup_transform("odom", "laser", Time.from_seconds(1.0))


def test_pruned_samples_are_seen() -> None:
    b = Buffer(cache_time_ns=2_000_000_000)
    b.set_transform(ts("odom", "base", 1.0, x=1.0))
    b.set_transform(ts("odom", "base", 2.0, x=2.0))
    assert b.lookup_transform("odom", "base", Time.from_seconds(1.5)).transform.translation.x \
        == pytest.approx(1.5)
    b.set_transform(ts("odom", "base", 3.5, x=3.5))
    b.set_transform(ts("odom", "base", 4.0, x=4.0))  # prunes the sample at 1.0
    with pytest.raises(ExtrapolationException):
        b.lookup_transform("odom", "base", Time.from_seconds(1.5))


def test_a_random_stream_answers_as_a_fresh_buffer_does() -> None:
    rng = random.Random(3)
    b = Buffer(cache_time_ns=1_000_000_000)
    edges = [("map", "odom"), ("odom", "base"), ("base", "laser"), ("base", "wheel")]
    frames = ["map", "odom", "base", "laser", "wheel"]
    t = 0.0
    for _ in range(600):
        if rng.random() < 0.4:
            t += rng.choice([0.0, 0.05, 0.1, 0.3])
            parent, child = rng.choice(edges)
            b.set_transform(ts(parent, child, t, x=rng.uniform(-1, 1), yaw=rng.uniform(-3, 3)),
                            is_static=child == "laser" and rng.random() < 0.3)
        target, source = rng.sample(frames, 2)
        when = rng.choice([Time(), Time.from_seconds(max(0.0, t - rng.uniform(0, 1.5)))])
        outcomes = []
        for buffer in (b, fresh(b)):
            try:
                outcomes.append(numbers(buffer.lookup_transform(target, source, when)))
            except Exception as exc:  # noqa: BLE001 - the same error either way
                outcomes.append((type(exc), str(exc)))
        assert outcomes[0] == outcomes[1], (target, source, when)
    assert b._memo  # it was used
