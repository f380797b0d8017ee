"""tf2 exception hierarchy (tf2/exceptions.h), with tf2's names.

``TransformException`` is the base; extrapolation errors come in three flavours, as in tf2,
so a caller can catch ``ExtrapolationException`` for all of them or a subclass for one.
"""

from __future__ import annotations


class TransformException(RuntimeError):
    """Base class of every tf2 error."""


class ConnectivityException(TransformException):
    """The two frames are in different, unconnected trees."""


class LookupException(TransformException):
    """A frame does not exist, or the tree is invalid (a loop)."""


class ExtrapolationException(TransformException):
    """The requested time is outside the data held for a link."""


class BackwardExtrapolationException(ExtrapolationException):
    """Requested time is older than the oldest data of a link."""


class ForwardExtrapolationException(ExtrapolationException):
    """Requested time is newer than the newest data of a link."""


class NoDataForExtrapolationException(ExtrapolationException):
    """A link has no data, or a single sample at another time."""


class InvalidArgumentException(TransformException):
    """An argument is malformed (empty frame id, leading '/', bad transform)."""


class TimeoutException(TransformException):
    """A wait for a transform ran out of time (kept for API parity with tf2_ros)."""


__all__ = [
    "TransformException",
    "ConnectivityException",
    "LookupException",
    "ExtrapolationException",
    "BackwardExtrapolationException",
    "ForwardExtrapolationException",
    "NoDataForExtrapolationException",
    "InvalidArgumentException",
    "TimeoutException",
]
