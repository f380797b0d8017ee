"""Wheel slip as specified in encoders.py: random slip grows with distance, speed and turning."""

import math

import numpy as np
import pytest

from core.sim.encoders import ENCODER_NOISE_PRESETS, EncoderNoise, WheelEncoders

RADIUS, TRACK, DT = 0.0975, 0.33, 0.01


def heading_error(noise: EncoderNoise, seed: int, v: float, w: float, seconds: float) -> tuple[float, float]:
    """(distance error, heading error) of dead reckoning from the ticks after driving (v, w)."""
    enc = WheelEncoders(RADIUS, noise, np.random.default_rng(seed))
    left, right = v - w * TRACK / 2, v + w * TRACK / 2
    for _ in range(int(seconds / DT)):
        enc.advance(left * DT, right * DT, DT)
    lt, rt = enc.ticks()
    m = enc.metres_per_tick
    dl, dr = lt * m, rt * m
    true_d, true_yaw = v * seconds, w * seconds
    return (dl + dr) / 2 - true_d, (dr - dl) / TRACK - true_yaw


def spread(noise, v, w, seconds, seeds=200):
    errs = np.array([heading_error(noise, s, v, w, seconds) for s in range(seeds)])
    return errs.std(axis=0)


def random_only(name: str, **over) -> EncoderNoise:
    base = ENCODER_NOISE_PRESETS[name]
    fields = dict(name=name, left_scale_error=0.0, right_scale_error=0.0, track_error=0.0,
                  slip_sigma=base.slip_sigma, slip_speed_gain=base.slip_speed_gain,
                  turn_slip_sigma=base.turn_slip_sigma)
    fields.update(over)
    return EncoderNoise(**fields)


def test_ideal_encoders_have_no_error_beyond_quantisation():
    d, yaw = heading_error(ENCODER_NOISE_PRESETS["ideal"], 0, 0.4, 0.3, 10.0)
    assert abs(d) < 1e-4 and abs(yaw) < 1e-3


def test_turning_in_place_loses_heading_about_one_degree_per_revolution_on_medium():
    w = 1.0
    seconds = 2 * math.pi / w  # one revolution in place
    _, yaw_sigma = spread(random_only("medium"), 0.0, w, seconds)
    assert 0.6 < math.degrees(yaw_sigma) < 1.6
    _, without_turn_slip = spread(random_only("medium", turn_slip_sigma=0.0), 0.0, w, seconds)
    assert yaw_sigma > 1.5 * without_turn_slip


def test_slip_grows_with_speed_for_the_same_distance():
    noise = random_only("medium", turn_slip_sigma=0.0)
    slow, _ = spread(noise, 0.2, 0.0, 10.0)  # 2 m
    fast, _ = spread(noise, 1.0, 0.0, 2.0)   # the same 2 m
    # variance × (1 + 1.0 s/m × speed): 1.2 vs 2.0 → σ ratio ≈ 1.29
    assert fast / slow == pytest.approx(math.sqrt(2.0 / 1.2), rel=0.15)


@pytest.mark.parametrize("low,high", [("low", "medium"), ("medium", "high")])
def test_presets_are_ordered(low, high):
    a = spread(ENCODER_NOISE_PRESETS[low], 0.3, 0.5, 6.0, seeds=60)
    b = spread(ENCODER_NOISE_PRESETS[high], 0.3, 0.5, 6.0, seeds=60)
    assert b[1] > a[1]
