"""A tf2 transform buffer with the behaviour of tf2::BufferCore (ros2/geometry2, rolling 0.39).

What it reproduces (see shared/reference/localization.md §6):

* ``lookup_transform(target, source, t)`` returns T_target←source (maps points in ``source``
  into ``target``), ``header.frame_id = target``, ``child_frame_id = source``;
* ``Time()`` (zero) means the latest common time of the chain: the oldest of the newest stamps of
  the dynamic links on the path (static links do not count); the result carries that stamp;
* between two samples: linear interpolation of translation, slerp of rotation; never
  extrapolation (Forward / Backward / NoData ``ExtrapolationException``); samples with different
  parents are not interpolated (the older one is used);
* per child frame a cache of ``cache_time`` (10 s) sorted by stamp; older data is pruned, data
  older than newest − cache_time is refused (TF_OLD_DATA); exact duplicates are dropped;
* static transforms hold one value, valid at every time; ``clear()`` keeps them;
* inserts are validated (self transform, empty ids, NaN, non-unit quaternion) and refused with
  tf2's log texts; a leading '/' is stripped on insert, rejected on lookup;
* error messages are tf2's, word for word, so users can search them.

There is no waiting: the simulation is single-threaded, no other thread can add data during a
wait, so a ``timeout`` behaves as tf2_ros does when nothing arrives (the plain error is raised).
Times are ``core.messages.Time`` (or int nanoseconds); internally integer nanoseconds.
"""

from __future__ import annotations

import logging
import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import Iterable, Union

from core.messages import (NANOS_PER_SEC, Duration, Header, Quaternion, Time, TFMessage, Transform,
                           TransformStamped, Vector3)
from core.tf.exceptions import (
    BackwardExtrapolationException,
    ConnectivityException,
    ExtrapolationException,
    ForwardExtrapolationException,
    InvalidArgumentException,
    LookupException,
    NoDataForExtrapolationException,
    TransformException,
)
from core.tf.transforms import (
    IDENTITY_QUAT,
    IDENTITY_VEC,
    Quat,
    Vec3,
    compose,
    invert,
    lerp,
    slerp,
)

_log = logging.getLogger("tf2")

TimeLike = Union[Time, int, None]

DEFAULT_CACHE_TIME_NS = 10 * NANOS_PER_SEC  # tf2 BufferCore::DEFAULT_CACHE_TIME
MAX_GRAPH_DEPTH = 1000  # tf2 BufferCore::MAX_GRAPH_DEPTH
QUATERNION_NORMALIZATION_TOLERANCE = 10e-3  # buffer_core.cpp
DEFAULT_AUTHORITY = "default_authority"  # tf2_ros Python Buffer.set_transform default
_NO_PARENT = "NO_PARENT"
_MAX_TIME = 2**63 - 1
_MEMO_SIZE = 256  # lookups remembered (target, source, time); the memo starts over when full


def display_time(ns: int) -> str:
    """tf2's displayTimePoint: seconds with 6 decimals."""
    sec, nsec = divmod(ns, NANOS_PER_SEC)
    return f"{sec + 1e-9 * nsec:.6f}"


def _to_ns(time: TimeLike) -> int:
    if time is None:
        return 0
    if isinstance(time, int):
        return time
    return time.sec * NANOS_PER_SEC + time.nanosec


# A sample is (parent, translation, rotation); stamps are held in a parallel list.
_Sample = tuple[str, Vec3, Quat]
# An error is (exception class, message).
_Error = tuple[type, str]


class _TimeCache:
    """Samples of one child frame, ascending by stamp (tf2 TimeCache keeps them newest-first)."""

    is_static = False
    __slots__ = ("max_ns", "stamps", "samples", "version")

    def __init__(self, max_ns: int) -> None:
        self.max_ns = max_ns
        self.stamps: list[int] = []
        self.samples: list[_Sample] = []
        self.version = 0  # bumped by every change of the samples (the lookup memo's key)

    def __len__(self) -> int:
        return len(self.stamps)

    def latest_stamp(self) -> int:
        return self.stamps[-1] if self.stamps else 0

    def oldest_stamp(self) -> int:
        return self.stamps[0] if self.stamps else 0

    def latest_parent(self) -> str | None:
        return self.samples[-1][0] if self.samples else None

    def insert(self, stamp: int, sample: _Sample) -> bool:
        """Insert a sample; False when it is older than the cache window (TF_OLD_DATA)."""
        stamps = self.stamps
        if stamps:
            latest = stamps[-1]
            # prune first, against the newest stamp held before this insert (as tf2)
            cut = 0
            while cut < len(stamps) and stamps[cut] + self.max_ns < latest:
                cut += 1
            if cut:
                del stamps[:cut]
                del self.samples[:cut]
                self.version += 1
            if stamp < latest - self.max_ns:
                return False
        pos = bisect_right(stamps, stamp)
        i = pos - 1
        while i >= 0 and stamps[i] == stamp:  # an exact duplicate is dropped
            if self.samples[i] == sample:
                return True
            i -= 1
        stamps.insert(pos, stamp)
        self.samples.insert(pos, sample)
        self.version += 1
        return True

    def clear(self) -> None:
        self.stamps.clear()
        self.samples.clear()
        self.version += 1

    def get(self, time: int, interpolate: bool = True) -> _Sample | _Error:
        """The sample at ``time`` (interpolated), or an extrapolation error (tf2 findClosest)."""
        stamps = self.stamps
        n = len(stamps)
        if n == 0:
            return (NoDataForExtrapolationException,
                    f"Lookup would require extrapolation at time {display_time(time)}, "
                    f"but only time {display_time(0)} is in the buffer")
        if time == 0:
            return self.samples[-1]
        if n == 1:
            if stamps[0] == time:
                return self.samples[0]
            return (NoDataForExtrapolationException,
                    f"Lookup would require extrapolation at time {display_time(time)}, "
                    f"but only time {display_time(stamps[0])} is in the buffer")
        latest, earliest = stamps[-1], stamps[0]
        if time == latest:
            return self.samples[-1]
        if time == earliest:
            return self.samples[0]
        if time > latest:
            return (ForwardExtrapolationException,
                    "Lookup would require extrapolation into the future.  Requested time "
                    f"{display_time(time)} but the latest data is at time {display_time(latest)}")
        if time < earliest:
            return (BackwardExtrapolationException,
                    "Lookup would require extrapolation into the past.  Requested time "
                    f"{display_time(time)} but the earliest data is at time "
                    f"{display_time(earliest)}")
        i = bisect_right(stamps, time) - 1  # newest sample at or before time; i + 1 is newer
        one = self.samples[i]
        if not interpolate:
            return one
        two = self.samples[i + 1]
        if one[0] != two[0]:  # parent changed between the samples: no interpolation
            return one
        ratio = (time - stamps[i]) / (stamps[i + 1] - stamps[i])
        return (one[0], lerp(one[1], two[1], ratio), slerp(one[2], two[2], ratio))


class _StaticCache:
    """The single value of a static transform, valid at every time (tf2 StaticCache)."""

    is_static = True
    __slots__ = ("sample", "version")

    def __init__(self) -> None:
        self.sample: _Sample | None = None
        self.version = 0

    def __len__(self) -> int:
        return 1

    def latest_stamp(self) -> int:
        return 0

    def oldest_stamp(self) -> int:
        return 0

    def latest_parent(self) -> str | None:
        return self.sample[0] if self.sample else None

    def insert(self, stamp: int, sample: _Sample) -> bool:
        self.sample = sample
        self.version += 1
        return True

    def clear(self) -> None:  # static data survives clear(), as in tf2
        pass

    def get(self, time: int, interpolate: bool = True) -> _Sample | _Error:
        return self.sample  # type: ignore[return-value]


_Cache = Union[_TimeCache, _StaticCache]


@dataclass
class FrameInfo:
    """One child frame, as tf2's allFramesAsYAML describes it."""

    frame_id: str
    parent: str
    broadcaster: str
    rate: float  # samples per second over the cached span (tf2's formula)
    most_recent_transform: Time
    oldest_transform: Time
    buffer_length: float  # seconds between oldest and newest sample
    is_static: bool
    num_samples: int


class Buffer:
    """tf2 transform buffer (BufferCore semantics, tf2_ros Python method names).

    ``Buffer()`` keeps 10 s of history per frame; pass ``cache_time`` (a Duration) or
    ``cache_time_ns`` to change it."""

    def __init__(self, cache_time: Duration | None = None, *,
                 cache_time_ns: int = DEFAULT_CACHE_TIME_NS) -> None:
        self.cache_time_ns = cache_time.nanoseconds() if cache_time is not None else cache_time_ns
        if self.cache_time_ns <= 0:
            raise ValueError(f"cache_time must be positive, got {self.cache_time_ns} ns")
        # every frame ever named (child or parent), in first-seen order; None = no cache (a root)
        self._frames: dict[str, _Cache | None] = {}
        self._authority: dict[str, str] = {}
        self.last_error: str = ""
        # lookup_transform's memo: (target, source, time) -> (the frames the walk read, with
        # their caches and versions; t; q; the result's time). Valid while none of those
        # caches changed or was replaced: the same walk would give the same numbers.
        self._memo: dict[tuple[str, str, int], tuple[tuple, Vec3, Quat, int]] = {}

    # --- insertion ----------------------------------------------------------------------------

    def set_transform(self, transform: TransformStamped, authority: str = DEFAULT_AUTHORITY,
                      is_static: bool = False) -> bool:
        """Add one transform. Returns False (and logs tf2's error) when it is refused."""
        frame_id = transform.header.frame_id.removeprefix("/")
        child = transform.child_frame_id.removeprefix("/")
        tr, rot = transform.transform.translation, transform.transform.rotation
        t = (tr.x, tr.y, tr.z)
        q = (rot.x, rot.y, rot.z, rot.w)
        errors = self._validate(frame_id, child, t, q, authority)
        if errors:
            for msg in errors:
                _log.error(msg)
            self.last_error = "\n".join(errors)
            return False
        cache = self._frames.get(child)
        if cache is None or cache.is_static != is_static:
            cache = _StaticCache() if is_static else _TimeCache(self.cache_time_ns)
            self._frames[child] = cache
        self._frames.setdefault(frame_id, None)
        stamp = transform.header.stamp.sec * NANOS_PER_SEC + transform.header.stamp.nanosec
        sample = (frame_id, tuple(map(float, t)), tuple(map(float, q)))
        if not cache.insert(stamp, sample):  # type: ignore[arg-type]
            msg = (f"TF_OLD_DATA ignoring data from the past for frame {child} at time "
                   f"{display_time(stamp)} according to authority {authority}\nPossible reasons "
                   "are listed at http://wiki.ros.org/tf/Errors%20explained")
            _log.warning(msg)
            self.last_error = msg
            return False
        self._authority[child] = authority
        return True

    def set_transform_static(self, transform: TransformStamped,
                             authority: str = DEFAULT_AUTHORITY) -> bool:
        """Add a static transform (tf2_ros ``set_transform_static``)."""
        return self.set_transform(transform, authority, is_static=True)

    def set_tf_message(self, msg: TFMessage, authority: str = DEFAULT_AUTHORITY,
                       is_static: bool = False) -> int:
        """Add every transform of a /tf or /tf_static message; returns how many were accepted."""
        return sum(self.set_transform(ts, authority, is_static) for ts in msg.transforms)

    @staticmethod
    def _validate(frame_id: str, child: str, t: Vec3, q: Quat, authority: str) -> list[str]:
        norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
        if (child and frame_id and child != frame_id and abs(norm2 - 1.0) < QUATERNION_NORMALIZATION_TOLERANCE
                and t[0] == t[0] and t[1] == t[1] and t[2] == t[2]):  # x == x: not NaN
            return []  # the common case, without building any message
        errors = []
        if child == frame_id:
            errors.append(
                f'TF_SELF_TRANSFORM: Ignoring transform from authority "{authority}" with '
                f'frame_id and  child_frame_id "{child}" because they are the same')
        if not child:
            errors.append(f'TF_NO_CHILD_FRAME_ID: Ignoring transform from authority '
                          f'"{authority}" because child_frame_id not set ')
        if not frame_id:
            errors.append(f'TF_NO_FRAME_ID: Ignoring transform with child_frame_id "{child}"  '
                          f'from authority "{authority}" because frame_id not set')
        values = (*t, *q)
        if any(math.isnan(v) for v in values):
            errors.append(
                f'TF_NAN_INPUT: Ignoring transform for child_frame_id "{child}" from authority '
                f'"{authority}" because of a nan value in the transform '
                f'({t[0]:f} {t[1]:f} {t[2]:f}) ({q[0]:f} {q[1]:f} {q[2]:f} {q[3]:f})')
        norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
        if not abs(norm2 - 1.0) < QUATERNION_NORMALIZATION_TOLERANCE:
            errors.append(
                f'TF_DENORMALIZED_QUATERNION: Ignoring transform for child_frame_id "{child}" '
                f'from authority "{authority}" because of an invalid quaternion in the '
                f'transform ({q[0]:f} {q[1]:f} {q[2]:f} {q[3]:f})')
        return errors

    def clear(self) -> None:
        """Drop all dynamic data; static transforms stay (tf2 BufferCore::clear)."""
        for cache in self._frames.values():
            if cache is not None:
                cache.clear()

    # --- queries ------------------------------------------------------------------------------

    def lookup_transform(self, target_frame: str, source_frame: str, time: TimeLike = None,
                         timeout: Duration | None = None) -> TransformStamped:
        """T_target←source at ``time`` (zero/None = latest common time).

        Raises LookupException, ConnectivityException, ExtrapolationException (a subclass) or
        InvalidArgumentException with tf2's messages. ``timeout`` is accepted for tf2_ros
        compatibility; nothing can arrive while waiting in a single-threaded loop."""
        time_ns = _to_ns(time)
        if target_frame == source_frame:
            if time_ns == 0:
                cache = self._frames.get(target_frame)
                time_ns = cache.latest_stamp() if cache is not None else 0
            return self._result(target_frame, source_frame, time_ns, IDENTITY_VEC, IDENTITY_QUAT)
        key = (target_frame, source_frame, time_ns)
        hit = self._memo.get(key)
        if hit is not None and self._memo_valid(hit[0]):
            return self._result(target_frame, source_frame, hit[3], hit[1], hit[2])
        self._check_arg("lookupTransform argument target_frame", target_frame)
        self._check_arg("lookupTransform argument source_frame", source_frame)
        seen: list[tuple[str, _Cache | None, int]] = []  # versions read before the samples
        out = self._walk(target_frame, source_frame, time_ns, True, seen)
        if isinstance(out[0], type):
            raise out[0](out[1])
        (t, q), time_out = out
        if len(self._memo) >= _MEMO_SIZE:
            self._memo.clear()
        self._memo[key] = (tuple(seen), t, q, time_out)
        return self._result(target_frame, source_frame, time_out, t, q)

    def _memo_valid(self, deps: tuple) -> bool:
        """Whether every frame a remembered lookup read still has the same cache, unchanged
        (a root that has since got a parent, or a cache replaced, fails too)."""
        frames = self._frames
        for name, cache, version in deps:
            now = frames.get(name)
            if now is not cache or (cache is not None and cache.version != version):
                return False
        return True

    def transform(self, pose: "PoseStamped", target_frame: str, time: TimeLike = None) -> "PoseStamped":
        """``pose`` re-expressed in ``target_frame`` (tf2_ros ``Buffer.transform`` for a
        PoseStamped). The lookup is at ``time`` when given, else at the pose's own stamp (zero:
        the latest common time). Raises what :meth:`lookup_transform` raises."""
        from core.tf.transforms import do_transform_pose_stamped

        if pose.header.frame_id == target_frame:
            return pose
        stamp = pose.header.stamp if time is None else time
        return do_transform_pose_stamped(pose, self.lookup_transform(target_frame, pose.header.frame_id, stamp))

    def lookup_transform_full(self, target_frame: str, target_time: TimeLike, source_frame: str,
                              source_time: TimeLike, fixed_frame: str,
                              timeout: Duration | None = None) -> TransformStamped:
        """Time travel: source at ``source_time`` → fixed frame → target at ``target_time``."""
        for name, frame in (("target_frame", target_frame), ("source_frame", source_frame),
                            ("fixed_frame", fixed_frame)):
            self._check_arg(f"lookupTransform argument {name}", frame)
        a = self.lookup_transform(fixed_frame, source_frame, source_time)
        b = self.lookup_transform(target_frame, fixed_frame, target_time)
        ta, tb = a.transform, b.transform
        t, q = compose(
            (tb.translation.x, tb.translation.y, tb.translation.z),
            (tb.rotation.x, tb.rotation.y, tb.rotation.z, tb.rotation.w),
            (ta.translation.x, ta.translation.y, ta.translation.z),
            (ta.rotation.x, ta.rotation.y, ta.rotation.z, ta.rotation.w),
        )
        return self._result(target_frame, source_frame, _to_ns(b.header.stamp), t, q)

    def can_transform(self, target_frame: str, source_frame: str, time: TimeLike = None,
                      timeout: Duration | None = None, return_debug_tuple: bool = False
                      ) -> bool | tuple[bool, str]:
        """Whether lookup_transform would succeed; never raises.

        With ``return_debug_tuple=True`` returns ``(ok, error_string)`` as tf2_ros does."""
        ok, msg = self._can_transform(target_frame, source_frame, _to_ns(time))
        return (ok, msg) if return_debug_tuple else ok

    def _can_transform(self, target: str, source: str, time_ns: int) -> tuple[bool, str]:
        if target == source:
            return True, ""
        for arg, frame in (("canTransform argument target_frame", target),
                           ("canTransform argument source_frame", source)):
            msg = self._invalid_frame_message(arg, frame)
            if msg:
                return False, msg
        out = self._walk(target, source, time_ns, False)
        if isinstance(out[0], type):
            return False, out[1]
        return True, ""

    def get_latest_common_time(self, target_frame: str, source_frame: str) -> Time:
        """The newest time at which the whole chain is known (tf2 getLatestCommonTime)."""
        if target_frame != source_frame:
            self._check_arg("getLatestCommonTime argument target_frame", target_frame)
            self._check_arg("getLatestCommonTime argument source_frame", source_frame)
        out = self._latest_common_time(target_frame, source_frame)
        if isinstance(out, tuple):
            raise out[0](out[1])
        return Time.from_nanoseconds(out)

    # --- introspection ------------------------------------------------------------------------

    def all_frame_names(self) -> list[str]:
        """Every frame the buffer knows (children and parents), in first-seen order."""
        return list(self._frames)

    def frames(self) -> dict[str, FrameInfo]:
        """Structured allFramesAsYAML: one entry per child frame that holds data."""
        out: dict[str, FrameInfo] = {}
        for name, cache in self._frames.items():
            if cache is None or cache.latest_parent() is None:
                continue
            if cache.is_static or len(cache) == 0:
                newest = oldest = 0
            else:
                newest, oldest = cache.latest_stamp(), cache.oldest_stamp()
            span = newest - oldest
            rate = len(cache) * 1e9 / (span if span > 100_000 else 100_000)  # tf2: ≥ 100 µs
            out[name] = FrameInfo(
                frame_id=name,
                parent=cache.latest_parent(),  # type: ignore[arg-type]
                broadcaster=self._authority.get(name, "no recorded authority"),
                rate=rate,
                most_recent_transform=Time.from_nanoseconds(newest),
                oldest_transform=Time.from_nanoseconds(oldest),
                buffer_length=span / NANOS_PER_SEC,
                is_static=cache.is_static,
                num_samples=len(cache),
            )
        return out

    def all_frames_as_yaml(self, current_time: TimeLike = None) -> str:
        """tf2's allFramesAsYAML text (what ``view_frames`` parses)."""
        if not self._frames:
            return "[]"
        now = _to_ns(current_time)
        lines = []
        for info in self.frames().values():
            newest = _to_ns(info.most_recent_transform)
            lines += [
                f"{info.frame_id}: ",
                f"  parent: '{info.parent}'",
                f"  broadcaster: '{info.broadcaster}'",
                f"  rate: {info.rate:.3f}",
                f"  most_recent_transform: {display_time(newest)}",
                f"  oldest_transform: {display_time(_to_ns(info.oldest_transform))}",
            ]
            if now != 0:
                lines.append(f"  transform_delay: {(now - newest) / NANOS_PER_SEC:.3f}")
            lines.append(f"  buffer_length: {info.buffer_length:.3f}")
        return "".join(line + "\n" for line in lines)

    def all_frames_as_string(self) -> str:
        """tf2's allFramesAsString: 'Frame X exists with parent Y.' per child frame."""
        out = []
        for name, cache in self._frames.items():
            if cache is None:
                continue
            parent = cache.latest_parent() or _NO_PARENT
            out.append(f"Frame {name} exists with parent {parent}.\n")
        return "".join(out)

    # --- internals ----------------------------------------------------------------------------

    @staticmethod
    def _result(target: str, source: str, time_ns: int, t: Vec3, q: Quat) -> TransformStamped:
        # t and q hold Python floats already (samples are stored as floats, and the tuple
        # math keeps them so), so the message takes them as they are
        sec, nanosec = divmod(time_ns, NANOS_PER_SEC)
        return TransformStamped(Header(Time(int(sec), int(nanosec)), target), source,
                                Transform(Vector3(t[0], t[1], t[2]),
                                          Quaternion(q[0], q[1], q[2], q[3])))

    def _check_arg(self, arg: str, frame: str) -> None:
        """tf2 validateFrameId, throwing flavour."""
        if not frame:
            raise InvalidArgumentException(
                f'Invalid argument "{frame}" passed to {arg} - in tf2 frame_ids cannot be empty')
        if frame[0] == "/":
            raise InvalidArgumentException(
                f"Invalid argument \"{frame}\" passed to {arg} - in tf2 frame_ids cannot start "
                "with a '/'")
        if frame not in self._frames:
            raise LookupException(f'"{frame}" passed to {arg} does not exist. ')

    def _invalid_frame_message(self, arg: str, frame: str) -> str:
        """tf2 validateFrameId, error-string flavour ('' when the frame is fine)."""
        if not frame:
            reason = "in tf2 frame_ids cannot be empty"
        elif frame[0] == "/":
            reason = "in tf2 frame_ids cannot start with a '/'"
        elif frame not in self._frames:
            reason = "frame does not exist"
        else:
            return ""
        return f'Invalid frame ID "{frame}" passed to {arg} - {reason}'

    def _loop_error(self) -> _Error:
        return (LookupException, "The tf tree is invalid because it contains a loop.\n"
                + self.all_frames_as_string() + "\n")

    def _walk(self, target: str, source: str, time_ns: int, accumulate: bool,
              seen: list | None = None):
        """tf2 walkToTopParent. Returns ((t, q), time_ns) or an error (class, message).
        ``seen`` (a list) collects (frame, cache, version) for every frame read, for the memo
        (the version taken before the samples: a change in between can only void the entry)."""
        if time_ns == 0:
            common = self._latest_common_time(target, source, seen)
            if isinstance(common, tuple):
                return common
            time_ns = common
        frames = self._frames
        src_t, src_q = IDENTITY_VEC, IDENTITY_QUAT
        frame = top = source
        extrapolation: _Error | None = None
        depth = 0
        while True:
            cache = frames.get(frame)
            if seen is not None:
                seen.append((frame, cache, 0 if cache is None else cache.version))
            if cache is None:  # the root of the tree has no cache
                top = frame
                break
            sample = cache.get(time_ns, accumulate)
            if isinstance(sample[0], type):  # no data here: there may still be a path
                top = frame
                extrapolation = sample
                break
            if frame == target:  # target is an ancestor of source
                return (src_t, src_q), time_ns
            if accumulate:
                src_t, src_q = compose(sample[1], sample[2], src_t, src_q)
            top = frame
            frame = sample[0]
            depth += 1
            if depth > MAX_GRAPH_DEPTH:
                return self._loop_error()

        tgt_t, tgt_q = IDENTITY_VEC, IDENTITY_QUAT
        frame = target
        depth = 0
        while frame != top:
            cache = frames.get(frame)
            if seen is not None:
                seen.append((frame, cache, 0 if cache is None else cache.version))
            if cache is None:
                break
            sample = cache.get(time_ns, accumulate)
            if isinstance(sample[0], type):
                return (sample[0], f"{sample[1]}, when looking up transform from frame "
                                   f"[{source}] to frame [{target}]")
            if frame == source:  # source is an ancestor of target
                return invert(tgt_t, tgt_q), time_ns
            if accumulate:
                tgt_t, tgt_q = compose(sample[1], sample[2], tgt_t, tgt_q)
            frame = sample[0]
            depth += 1
            if depth > MAX_GRAPH_DEPTH:
                return self._loop_error()

        if frame != top:
            if extrapolation is not None:
                return (extrapolation[0], f"{extrapolation[1]}, when looking up transform from "
                                          f"frame [{source}] to frame [{target}]")
            return self._connectivity_error(source, target)
        if not accumulate:
            return (IDENTITY_VEC, IDENTITY_QUAT), time_ns
        inv_t, inv_q = invert(tgt_t, tgt_q)
        return compose(inv_t, inv_q, src_t, src_q), time_ns

    @staticmethod
    def _connectivity_error(source: str, target: str) -> _Error:
        return (ConnectivityException,
                f"Could not find a connection between '{target}' and '{source}' because they "
                "are not part of the same tree.Tf has two or more unconnected trees.")

    def _latest_common_time(self, target: str, source: str,
                            seen: list | None = None) -> int | _Error:
        """tf2 getLatestCommonTime: min over the newest stamps of the dynamic links on the path
        (``seen``: as :meth:`_walk`'s)."""
        frames = self._frames
        if source == target:
            cache = frames.get(source)
            if seen is not None:
                seen.append((source, cache, 0 if cache is None else cache.version))
            return cache.latest_stamp() if cache is not None else 0
        chain: list[tuple[int, str]] = []  # (newest stamp, parent) walking up from source
        common = _MAX_TIME
        frame, depth = source, 0
        while True:
            cache = frames.get(frame)
            if seen is not None:
                seen.append((frame, cache, 0 if cache is None else cache.version))
            parent = cache.latest_parent() if cache is not None else None
            if parent is None:
                break
            stamp = cache.latest_stamp()  # type: ignore[union-attr]
            if stamp != 0:
                common = min(common, stamp)
            chain.append((stamp, parent))
            frame = parent
            if frame == target:
                return 0 if common == _MAX_TIME else common
            depth += 1
            if depth > MAX_GRAPH_DEPTH:
                return self._loop_error()

        ancestors = {parent for _, parent in chain}
        common = _MAX_TIME
        common_parent = None
        frame, depth = target, 0
        while True:
            cache = frames.get(frame)
            if seen is not None:
                seen.append((frame, cache, 0 if cache is None else cache.version))
            parent = cache.latest_parent() if cache is not None else None
            if parent is None:
                break
            stamp = cache.latest_stamp()  # type: ignore[union-attr]
            if stamp != 0:
                common = min(common, stamp)
            if parent in ancestors:
                common_parent = parent
                break
            frame = parent
            if frame == source:
                return 0 if common == _MAX_TIME else common
            depth += 1
            if depth > MAX_GRAPH_DEPTH:
                return self._loop_error()

        if common_parent is None:
            return self._connectivity_error(source, target)
        for stamp, parent in chain:
            if stamp != 0:
                common = min(common, stamp)
            if parent == common_parent:
                break
        return 0 if common == _MAX_TIME else common


def transforms_from(items: Iterable[TransformStamped]) -> TFMessage:
    """Wrap transforms into a tf2_msgs/TFMessage (what /tf and /tf_static carry)."""
    return TFMessage(transforms=list(items))


__all__ = [
    "Buffer",
    "FrameInfo",
    "TransformException",
    "ExtrapolationException",
    "DEFAULT_CACHE_TIME_NS",
    "display_time",
    "transforms_from",
]
