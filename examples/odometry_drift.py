"""Drive the P3DX round a loop and plot how far each odometry drifts from the truth.

    python examples/odometry_drift.py [--laps 2] [--noise high] [--out drift.png]

The robot drives a rectangle round the first row of tables by dead reckoning (Session.drive:
/cmd_vel at 10 Hz, as a teleop node), while a subscriber (Session.subscribe, as rclpy's
create_subscription) keeps every wheel odometry (/RosAria/pose), lidar odometry (/laser_odom)
and fused (/odometry/filtered) message. Each is anchored at the true start pose and compared
with /ground_truth at its stamp; the plot shows position error against distance driven.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from core import Session  # noqa: E402
from core.geometry import Pose2D  # noqa: E402

TOPICS = {"wheel (/RosAria/pose)": "/RosAria/pose", "lidar (/laser_odom)": "/laser_odom",
          "EKF (/odometry/filtered)": "/odometry/filtered"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--laps", type=int, default=2)
    parser.add_argument("--noise", default="high", help="encoder noise: ideal, low, medium, high")
    parser.add_argument("--out", default="drift.png")
    args = parser.parse_args()

    s = Session({"world": "maps/lab_world.yaml", "map": "maps/lab.yaml", "people": False,
                 "encoder_noise": args.noise, "start": [1.0, 1.0, 0]}, seed=1)
    truth: dict[int, Pose2D] = {}
    seen: dict[str, list[tuple[int, Pose2D]]] = {name: [] for name in TOPICS}
    s.subscribe("/ground_truth", lambda m: truth.__setitem__(
        m.header.stamp.nanoseconds(), Pose2D.from_pose(m.pose.pose)))
    for name, topic in TOPICS.items():
        s.subscribe(topic, lambda m, name=name: seen[name].append(
            (m.header.stamp.nanoseconds(), Pose2D.from_pose(m.pose.pose))))
    start = s.ground_truth_pose()

    for _ in range(args.laps):  # 6 m east, 1.5 m north, back, down: a 15 m loop
        for length in (6.0, 1.5, 6.0, 1.5):
            s.drive(0.4, 0.0, length / 0.4)
            s.run(1.5)  # brake
            s.drive(0.0, 0.5, (math.pi / 2) / 0.5)
            s.run(1.0)

    fig, ax = plt.subplots(figsize=(8, 4))
    for name, samples in seen.items():
        xs, ys, travelled, last = [], [], 0.0, None
        for stamp, pose in samples:
            if stamp not in truth:
                continue
            t = truth[stamp]
            if last is not None:
                travelled += math.hypot(t.x - last.x, t.y - last.y)
            last = t
            est = start.compose(pose)
            xs.append(travelled)
            ys.append(math.hypot(est.x - t.x, est.y - t.y))
        ax.plot(xs, ys, label=f"{name}: {ys[-1]:.3f} m after {xs[-1]:.1f} m")
        print(f"{name:28s} drift {100 * ys[-1] / max(xs[-1], 1e-9):5.2f} % of {xs[-1]:.1f} m")
    ax.set_xlabel("distance driven (m)")
    ax.set_ylabel("position error (m)")
    ax.set_title(f"odometry drift, encoder noise {args.noise}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(args.out, dpi=100, bbox_inches="tight")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
