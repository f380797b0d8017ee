"""Draw the lessons' images into static/lessons/img/ (run from the project root):

    .venv/bin/python static/lessons/make_images.py

* ``tf_tree.png``: the lab's TF tree as a running Session has it (frame, parent, who
  publishes it), for the TF lesson;
* ``inflation_cost.png``: the inflation layer's cost against the distance to an obstacle for
  the lab's parameters and two other ``cost_scaling_factor`` values, computed by navlab's own
  ``core.nav.layers.inflation_cost``, for the costmaps lesson.

Both are made from navlab's code, so they change when it does; tests/test_lessons.py checks
that the images the lessons link exist.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from core.nav.layers import InflationLayer, inflation_cost  # noqa: E402
from core.session import Session  # noqa: E402

IMG = Path(__file__).resolve().parent / "img"
MAIN_FRAMES = ("map", "odom", "base_footprint", "base_link", "laser")


def tf_tree(path: Path) -> None:
    """The REP 105 chain of the lab (map → ... → laser) with each edge's broadcaster."""
    session = Session(ROOT / "scenarios" / "lab_amcl.yaml")
    session.run(1.0)
    frames = session.tf.frames()
    fig, ax = plt.subplots(figsize=(4.2, 5.0), dpi=100)
    ax.set_axis_off()
    for i, name in enumerate(MAIN_FRAMES):
        y = len(MAIN_FRAMES) - 1 - i
        ax.text(0.5, y, name, ha="center", va="center", fontsize=12, family="monospace",
                bbox={"boxstyle": "round,pad=0.4", "fc": "#e8f0fa", "ec": "#1f5f99"})
        info = frames.get(name)
        if info is None or i == 0:
            continue
        static = info.is_static
        ax.annotate("", xy=(0.5, y + 0.25), xytext=(0.5, y + 0.75),
                    arrowprops={"arrowstyle": "<-", "color": "#8e44ad" if static else "#1f5f99",
                                "linestyle": "--" if static else "-"})
        label = f"{info.broadcaster}" + (" (static)" if static else "")
        ax.text(0.56, y + 0.5, label, va="center", fontsize=9, color="#333333")
    ax.set_xlim(0.0, 1.6)
    ax.set_ylim(-0.6, len(MAIN_FRAMES) - 0.4)
    ax.set_title("TF in scenarios/lab_amcl.yaml", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def inflation_profile(path: Path) -> None:
    """Cost against distance for the global costmap's parameters of the lab."""
    session = Session()
    layered = session.nav.global_costmap.layered  # Costmap2DROS's LayeredCostmap
    inflation = next(layer for layer in layered.layers if isinstance(layer, InflationLayer))
    node = "/global_costmap/global_costmap"
    radius, factor, resolution = session.get_parameters(
        node, ["inflation_layer.inflation_radius", "inflation_layer.cost_scaling_factor",
               "resolution"])
    r_in = inflation.inscribed_radius  # from the P3DX footprint
    cells = np.arange(0, int(np.ceil(0.8 / resolution)) + 1)
    fig, ax = plt.subplots(figsize=(6.0, 3.4), dpi=100)
    for k in (factor, 1.0, 10.0):
        cost = inflation_cost(cells, resolution, r_in, k, radius)
        ax.plot(cells * resolution, cost, marker=".", drawstyle="steps-mid",
                label=f"cost_scaling_factor {k:g}" + (" (lab)" if k == factor else ""))
    ax.axvline(r_in, color="#888888", linestyle=":")
    ax.text(r_in + 0.01, 240, f"inscribed radius {r_in:.2f} m", fontsize=8)
    ax.axvline(radius, color="#888888", linestyle="--")
    ax.text(radius + 0.01, 200, f"inflation_radius {radius:g} m", fontsize=8)
    ax.set_xlabel("distance to the nearest obstacle cell (m)")
    ax.set_ylabel("cost")
    ax.set_ylim(0, 260)
    ax.legend(fontsize=8)
    ax.set_title("Inflation layer, the lab's global costmap", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(folder: Path = IMG) -> list[Path]:
    """Draw every image into ``folder``; returns their paths."""
    folder.mkdir(exist_ok=True)
    out = [folder / "tf_tree.png", folder / "inflation_cost.png"]
    tf_tree(out[0])
    inflation_profile(out[1])
    return out


if __name__ == "__main__":
    print("wrote", ", ".join(str(p) for p in main()))
