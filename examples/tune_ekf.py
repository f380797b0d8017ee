"""Tune the EKF: run one round of goals with several ekf_filter_node configurations and compare
each fused estimate's ATE / RPE against ground truth.

    python examples/tune_ekf.py [--duration 60] [--noise high]

Each variant is a scenario (a dict, as a scenario file would hold it) whose ``parameters``
override ekf_filter_node's block of scenarios/params/ekf.yaml, as a launch file would; the run
is Session.run_scenario(), the same as ``navlab run``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core import Session  # noqa: E402

POSE_XYZ_VYAW = [True, True, True, False, False, False, False, False, False,
                 False, False, True, False, False, False]
TWIST_VX_VYAW = [False] * 6 + [True, False, False, False, False, True] + [False] * 3
VARIANTS = {
    "seed report (file)": {},
    "wheel pose absolute": {"odom0_differential": False},
    "both as twists": {"odom0_config": TWIST_VX_VYAW, "odom1_config": TWIST_VX_VYAW},
    "wheel only": {"odom1_config": [False] * 15},
}


def run(variant: dict, duration: float, noise: str, seed: int):
    scenario = {"world": "maps/lab_world.yaml", "map": "maps/lab.yaml", "people": False,
                "encoder_noise": noise, "start": [1.45, 1.0, 0], "duration": duration,
                "task": {"kind": "goals", "poses": [[4.6, 3.6, 0], [7.5, 1.0, -90],
                                                    [1.45, 1.2, 180]]}}
    if variant:
        scenario["parameters"] = {"ekf_filter_node": variant}
    return Session(scenario, seed=seed).run_scenario()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--noise", default="high")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    print(f"{'variant':24s} {'outcome':10s} {'ATE m':>7s} {'RPE m/1s':>9s} {'RPE deg/1s':>10s}")
    for name in args.variants:
        r = run(VARIANTS[name], args.duration, args.noise, args.seed)
        e = r.estimates["filtered"]
        print(f"{name:24s} {r.outcome:10s} {e.ate_rmse_m:7.3f} {e.rpe_trans_rmse_m:9.4f} "
              f"{e.rpe_rot_rmse_deg:10.2f}")


if __name__ == "__main__":
    main()
