"""The sim loop does not starve the page: at "max" a speed change from another thread (the
web server's) is taken up within a frame, and while it waits the simulation barely runs on."""

from __future__ import annotations

import math
import threading
import time

from app.sim_loop import SimLoop
from core.session import Session


def test_speed_change_at_max_is_taken_up_within_a_frame():
    session = Session()
    loop = SimLoop(session, speed=math.inf)
    loop.start()
    try:
        time.sleep(1.0)  # flat out
        with loop.lock:
            assert session.time > 1.0, "max speed ran slower than real time"
        sim0 = session.time
        t0 = time.monotonic()
        setter = threading.Thread(target=loop.set_speed, args=(1.0,))
        setter.start()
        setter.join(timeout=1.0)
        assert not setter.is_alive(), "set_speed waited for the loop's lock"
        while loop._speed != 1.0:  # the loop's own value, not the request
            assert time.monotonic() - t0 < 0.3, "the loop did not take up 1x within 300 ms"
            time.sleep(0.002)
        latency = time.monotonic() - t0
        assert latency < 0.3
        assert session.time - sim0 < 5.0  # was ~270 sim s before the loop yielded
        assert loop.speed == 1.0
    finally:
        loop.stop()


def test_step_request_while_paused_does_not_wait_for_the_lock():
    session = Session()
    loop = SimLoop(session, speed=0.0)
    with loop.lock:  # the loop thread is busy: the request is still recorded at once
        done = threading.Thread(target=loop.request_step, args=(0.5,))
        done.start()
        done.join(timeout=1.0)
        assert not done.is_alive()
    loop.iterate(0.0)
    assert abs(session.time - 0.5) < 1e-9
