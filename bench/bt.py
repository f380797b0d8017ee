"""Benchmark: cost per node visit of core.bt against py_trees, on the same three trees.

    python bench/bt.py [--ticks N]

Trees: a Sequence of 100 succeeding leaves; a 17-node Nav2-shaped tree (all reactive
controls, the deepest leaf RUNNING); a 10-level nesting of Sequences. A "node visit" is one
node ticked; visits per tree tick are counted from core.bt's tick counters, and py_trees
visits the same nodes for these trees. Timing uses the best of 5 runs (perf_counter).
Targets (issue 3): <= 1 us per visit and >= 4x faster than py_trees.
"""

from __future__ import annotations

import argparse
import time

import py_trees

from core.bt import ActionNodeBase, BehaviorTreeFactory, NodeStatus

S = '<AlwaysSuccess/>'
F = '<AlwaysFailure/>'
R = '<Running/>'


class Running(ActionNodeBase):
    __slots__ = ()

    def tick(self):
        return NodeStatus.RUNNING


def seq100():
    ours = f'<Sequence>{S * 100}</Sequence>'
    pt = py_trees.composites.Sequence("root", memory=False,
                                      children=[py_trees.behaviours.Success(f"s{i}")
                                                for i in range(100)])
    return ours, pt


def nav2_shaped():
    ours = (f'<ReactiveFallback><ReactiveSequence>{S}{S}<ReactiveFallback>'
            f'<Inverter>{S}</Inverter>{F}<ReactiveSequence>{S}{S}{S}{S}{R}</ReactiveSequence>'
            f'</ReactiveFallback></ReactiveSequence><ReactiveSequence>{S}{R}</ReactiveSequence>'
            f'</ReactiveFallback>')
    b = py_trees.behaviours
    c = py_trees.composites
    inner = c.Sequence("rs3", memory=False, children=[b.Success("c5"), b.Success("c6"),
                                                      b.Success("c7"), b.Success("c9"),
                                                      b.Running("a1")])
    rf2 = c.Selector("rf2", memory=False, children=[
        py_trees.decorators.Inverter("inv", b.Success("c3")), b.Failure("c4"), inner])
    rs1 = c.Sequence("rs1", memory=False, children=[b.Success("c1"), b.Success("c2"), rf2])
    rs4 = c.Sequence("rs4", memory=False, children=[b.Success("c8"), b.Running("a2")])
    return ours, c.Selector("root", memory=False, children=[rs1, rs4])


def nested10():
    ours = S
    for _ in range(10):
        ours = f'<Sequence>{S}{ours}</Sequence>'
    pt = py_trees.behaviours.Success("leaf")
    for i in range(10):
        pt = py_trees.composites.Sequence(f"seq{i}", memory=False,
                                          children=[py_trees.behaviours.Success(f"l{i}"), pt])
    return ours, pt


def time_per_tick(fn, ticks: int) -> float:
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(ticks):
            fn()
        best = min(best, (time.perf_counter() - t0) / ticks)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ticks", type=int, default=2000)
    args = ap.parse_args()
    factory = BehaviorTreeFactory()
    factory.register_node_type("Running", Running)
    print(f"{'tree':<22}{'nodes':>6}{'visits':>8}{'core.bt us/visit':>18}"
          f"{'py_trees us/visit':>19}{'ratio':>8}")
    for label, make in (("Sequence of 100", seq100), ("Nav2-shaped (17)", nav2_shaped),
                        ("10-level nesting", nested10)):
        xml, pt_root = make()
        tree = factory.create_tree_from_text(
            f'<root BTCPP_format="4"><BehaviorTree ID="B">{xml}</BehaviorTree></root>')
        tree.tick_exactly_once()
        before = sum(n.tick_count for n in tree.nodes)
        tree.tick_exactly_once()
        visits = sum(n.tick_count for n in tree.nodes) - before
        ours = time_per_tick(tree.tick_exactly_once, args.ticks) / visits * 1e6
        pt_root.setup_with_descendants()
        theirs = time_per_tick(pt_root.tick_once, max(args.ticks // 5, 50)) / visits * 1e6
        print(f"{label:<22}{len(tree.nodes):>6}{visits:>8}{ours:>18.3f}{theirs:>19.3f}"
              f"{theirs / ours:>7.1f}x")


if __name__ == "__main__":
    main()
