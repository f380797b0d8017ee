"""Hostile files (issue 7, section 4): every loader refuses, fast and in bounded memory, what
would exhaust memory, hang or crash it, with file, line, field and the limit in the message.

Covered: YAML (scenario, map YAML, world, ROS 2 parameters, footprint strings) through the one
reader core.io.yaml_files; map images; costmap geometry; URDF. Property-based fuzzing checks that
every input either loads or raises our error type (a ValueError naming the file).
"""

from __future__ import annotations

import gc
import math
import re
import resource
import struct
import time
import tracemalloc
import zlib
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from core import paths
from core.io.map_server import MAX_MAP_CELLS, MapError, load_map, read_map_yaml
from core.io.params import ParamsError, load_params, parameters_for
from core.io.yaml_files import (MAX_ALIAS_NODES, MAX_DEPTH, MAX_YAML_BYTES, YamlFileError,
                                parse_yaml)
from core.nav.costmap_2d import Costmap2D, CostmapSizeError
from core.nav.footprint import parse_footprint
from core.robot_description import RobotDescriptionError, load_robot_description
from core.scenario import Scenario, ScenarioError, load_scenario
from core.session import Session
from core.sim.world import WorldError, load_world

MB = 1 << 20
LAB_WORLD = paths.MAPS / "lab_world.yaml"
LAB_MAP = paths.MAPS / "lab.yaml"
NAV2_PARAMS = paths.SCENARIOS / "params" / "nav2_params.yaml"
P3DX = paths.URDF / "p3dx.urdf"


@contextmanager
def bounded(seconds: float = 3.0, traced_mb: float = 50.0, rss_mb: float = 200.0) -> Iterator[None]:
    """The block ends within ``seconds`` of this thread's CPU time (the work the loader does,
    with tracemalloc's overhead, whatever else the machine runs: the wall clock of a loaded CI
    machine once read 1.11 s for a refusal that takes 0.01 s here), with a tracemalloc peak under ``traced_mb`` and the
    process's peak RSS grown by less than ``rss_mb`` (C allocations, e.g. PIL's, count there)."""
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    gc.collect()  # a collection of the whole suite's heap is not the loader's time
    tracemalloc.start()
    start = time.thread_time()
    try:
        yield
    finally:
        elapsed = time.thread_time() - start
        peak = tracemalloc.get_traced_memory()[1] / MB
        tracemalloc.stop()
    rss_growth = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - rss_before
    assert elapsed < seconds, f"took {elapsed:.2f} s"
    assert peak < traced_mb, f"traced peak {peak:.1f} MB"
    assert rss_growth < rss_mb, f"peak RSS grew {rss_growth:.0f} MB"


def refused(error: type[Exception], call: Callable[[], object], *parts: str, **limits: float) -> str:
    """Run ``call`` under :func:`bounded`; it must raise ``error`` whose message contains every
    one of ``parts``. Returns the message."""
    with bounded(**limits), pytest.raises(error) as info:
        call()
    message = str(info.value)
    for part in parts:
        assert part in message, f"{part!r} not in {message!r}"
    return message


# --- YAML documents that explode ------------------------------------------------------------

def alias_bomb(key: str = "lol") -> str:
    """A 'billion laughs': nine levels of nine aliases, 9**9 nodes once expanded (~500 bytes)."""
    text = f'{key}0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for i in range(1, 9):
        text += f"{key}{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n"
    return text


BOMB_LINE = 6  # the alias that takes the expansion past MAX_ALIAS_NODES: 9 + 81 + ... > 100 000


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def test_the_reader_refuses_an_alias_bomb_before_expanding(tmp_path: Path) -> None:
    text = alias_bomb()
    assert len(text) < 600
    message = refused(YamlFileError, lambda: parse_yaml(text, "s.yaml"), f"s.yaml:{BOMB_LINE}: ",
                      "YAML alias '*a", f"aliases may add at most {MAX_ALIAS_NODES} nodes",
                      seconds=1.0, traced_mb=5.0)
    assert re.search(r"expands to \d+ nodes", message)


def test_the_reader_refuses_a_recursive_alias_and_deep_nesting() -> None:
    refused(YamlFileError, lambda: parse_yaml("x: 1\nself: &a [1, *a]\n", "r.yaml"),
            "r.yaml:2: YAML alias '*a' sits inside the node it names", seconds=1.0)
    refused(YamlFileError, lambda: parse_yaml("&a {k: *a}\n", "r.yaml"), "r.yaml:1: ",
            "recursive structure", seconds=1.0)
    deep = "x: " + "[" * 100 + "]" * 100 + "\n"
    refused(YamlFileError, lambda: parse_yaml(deep, "d.yaml"),
            f"d.yaml:1: YAML nesting deeper than {MAX_DEPTH} levels", seconds=1.0)
    block = "".join(" " * i + f"k{i}:\n" for i in range(100))
    refused(YamlFileError, lambda: parse_yaml(block, "b.yaml"),
            f"b.yaml:{MAX_DEPTH}: YAML nesting deeper than {MAX_DEPTH} levels", seconds=1.0)
    deeper = "x: " + "[" * 5000 + "]" * 5000 + "\n"  # PyYAML alone: RecursionError
    refused(YamlFileError, lambda: parse_yaml(deeper, "d.yaml"), "d.yaml:1: ", seconds=1.0)
    # aliases may not nest deeper either: each level holds the one before
    chain = "l0: &a0 [1]\n" + "".join(f"l{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 80))
    refused(YamlFileError, lambda: parse_yaml(chain, "c.yaml"), "c.yaml:", "nests the document",
            f"limited to {MAX_DEPTH}", seconds=1.0)


def test_the_reader_keeps_what_real_files_use() -> None:
    doc = parse_yaml("a: 1e-3\nb: 1.0e300\nc: -2E+2\nd: .nan\ne: '1e3'\n"
                     "base: &b {x: 1, y: 2}\nderived:\n  <<: *b\n  x: 3\n", "f.yaml")
    assert doc["a"] == 1e-3 and doc["b"] == 1e300 and doc["c"] == -200.0
    assert math.isnan(doc["d"]) and doc["e"] == "1e3"
    assert doc["derived"] == {"x": 3, "y": 2}  # a merge key's value may be overridden: no warning
    assert doc.line_of("derived") == 7 and doc["derived"].line_of("x") == 9


def test_duplicate_keys_warn_with_both_lines_and_the_last_wins(tmp_path: Path) -> None:
    params = write(tmp_path, "params.yaml", "amcl:\n  ros__parameters:\n    max_vel: 1.0\n"
                   "    alpha1: 0.2\n    max_vel: 2.0\n")
    warnings: list[str] = []
    sets = load_params(params, warnings)
    assert sets["/amcl"]["max_vel"] == 2.0 and sets["/amcl"].lines["max_vel"] == 5
    assert warnings == [f"{params}:5: duplicate key 'max_vel' (first at line 3); the last one "
                        f"wins, as in rcl and PyYAML"]
    # without a list, the warning goes through Python's warnings, not silently
    with pytest.warns(UserWarning, match=r"params.yaml:5: duplicate key 'max_vel'"):
        load_params(params)


def test_many_wildcards_in_a_parameter_file_match_in_linear_time(tmp_path: Path) -> None:
    key = "/" + "/".join(["**"] * 200) + "/nowhere"  # a recursive matcher tries C(206, 6) splits
    params = write(tmp_path, "w.yaml", NAV2_PARAMS.read_text() + f"{key}:\n  ros__parameters:\n    x: 1\n")
    with bounded(seconds=2.0, traced_mb=20.0):
        sets = load_params(params)
        for node in ("/local_costmap/local_costmap", "/controller_server", "/a/b/c/d/e/f/g"):
            assert "x" not in parameters_for(sets, node)
    assert parameters_for(sets, "/a/b/nowhere")["x"] == 1


def test_duplicate_keys_reach_session_warnings(tmp_path: Path) -> None:
    world = write(tmp_path, "world.yaml", LAB_WORLD.read_text() + "name: again\n")
    first = next(i for i, l in enumerate(LAB_WORLD.read_text().splitlines(), 1)
                 if l.startswith("name:"))
    last = len(LAB_WORLD.read_text().splitlines()) + 1
    map_yaml = write(tmp_path, "lab.yaml", LAB_MAP.read_text() + "negate: 0\n")
    (tmp_path / "lab.pgm").write_bytes((paths.MAPS / "lab.pgm").read_bytes())
    scenario = write(tmp_path, "s.yaml", f"seed: 1\nworld: {world}\nmap: {map_yaml}\nseed: 2\n")
    loaded = load_scenario(scenario)
    assert loaded.seed == 2
    assert loaded.warnings == [f"{scenario}:4: duplicate key 'seed' (first at line 1); the last "
                               f"one wins, as in rcl and PyYAML"]
    session = Session(loaded)
    warnings = session.warnings
    assert loaded.warnings[0] in warnings
    assert f"{world}:{last}: duplicate key 'name' (first at line {first}); the last one wins, as in rcl and PyYAML" in warnings
    assert any(w.startswith(f"{map_yaml}:8: duplicate key 'negate' (first at line 5)") for w in warnings)


@pytest.mark.parametrize("kind", ["scenario", "params", "world", "map"])
def test_every_yaml_loader_refuses_bombs_recursion_and_size(tmp_path: Path, kind: str) -> None:
    load, error = {"scenario": (load_scenario, ScenarioError), "params": (load_params, ParamsError),
                   "world": (load_world, WorldError), "map": (load_map, MapError)}[kind]
    bomb = write(tmp_path, f"{kind}.yaml", alias_bomb())
    refused(error, lambda: load(bomb), f"{bomb}:{BOMB_LINE}: YAML alias '*a",
            f"at most {MAX_ALIAS_NODES} nodes", seconds=2.0, traced_mb=10.0)
    loop = write(tmp_path, f"{kind}_loop.yaml", "a: 1\nb: &x {c: *x}\n")
    refused(error, lambda: load(loop), f"{loop}:2: YAML alias '*x' sits inside the node it names",
            seconds=2.0)
    big = write(tmp_path, f"{kind}_big.yaml", "# padding\n" * (MAX_YAML_BYTES // 10 + 1))
    refused(error, lambda: load(big), f"{big}: larger than {MAX_YAML_BYTES} bytes",
            "at most 1048576 bytes (1 MiB)", seconds=2.0, traced_mb=5.0)


def test_session_refuses_a_bombed_scenario_world_map_or_params(tmp_path: Path) -> None:
    bomb = write(tmp_path, "bomb.yaml", alias_bomb())
    refused(ScenarioError, lambda: Session(bomb), f"{bomb}:{BOMB_LINE}:", seconds=2.0)
    for field, error in (("world", WorldError), ("map", MapError), ("nav2_params", ParamsError)):
        scenario = write(tmp_path, f"s_{field}.yaml", f"{field}: {bomb}\n")
        refused(error, lambda: Session(scenario), f"{bomb}:{BOMB_LINE}: YAML alias", seconds=5.0,
                traced_mb=60.0)


# --- scenarios --------------------------------------------------------------------------------

def test_binary_scenario_names_the_file_and_line(tmp_path: Path) -> None:
    binary = write(tmp_path, "s.yaml", b"seed: 1\nname: \xff\xfe\x00\x01\n")
    refused(ScenarioError, lambda: load_scenario(binary),
            f"{binary}:2: not UTF-8 text: byte 0xff at offset 14 (a binary file?)", seconds=1.0)
    control = write(tmp_path, "c.yaml", "seed: 1\nname: a\x00b\n")
    refused(ScenarioError, lambda: load_scenario(control),
            f"{control}:2: not YAML text: character U+0000 is not allowed", seconds=1.0)
    refused(ScenarioError, lambda: Session(binary), str(binary), seconds=1.0)


def test_scenario_numbers_are_yaml_1_2_floats_and_must_be_finite(tmp_path: Path) -> None:
    ok = load_scenario(write(tmp_path, "ok.yaml", "start: [1.5e0, 1e0, 9.0e1]\n"))
    assert ok.start == pytest.approx((1.5, 1.0, math.pi / 2))
    huge = write(tmp_path, "huge.yaml", "name: x\nstart:\n  - 1.0e300\n  - 1.0\n  - 0\n")
    refused(ScenarioError, lambda: load_scenario(huge),
            f"{huge}:3: field 'start[0]' (x): expected a finite number within ±100000 m, got 1e+300")
    nan = write(tmp_path, "nan.yaml", "start: [1.0, .nan, 0]\n")
    refused(ScenarioError, lambda: load_scenario(nan),
            f"{nan}:1: field 'start[1]' (y): expected a finite number within ±100000 m, got nan")
    refused(ScenarioError, lambda: Session(nan), f"{nan}:1: field 'start[1]'")
    bad_path = write(tmp_path, "p.yaml", 'world: "a\\0b"\n')
    refused(ScenarioError, lambda: load_scenario(bad_path),
            f"{bad_path}:1: field 'world': expected a file path")


def test_start_pose_in_a_wall_or_off_the_map_warns_with_file_and_line(tmp_path: Path) -> None:
    world = load_world(LAB_WORLD)
    wall = world.walls[0]
    x, y = (float(v) for v in wall.points[0])  # on a wall's centre line: inside the wall
    inside = write(tmp_path, "in.yaml", f"name: stuck\nstart: [{x}, {y}, 0]\n")
    session = Session(inside)
    assert any(w.startswith(f"{inside}:2: field 'start': the robot starts at ({x:g}, {y:g}), "
                            f"inside wall '{wall.name}' of the world {LAB_WORLD}")
               for w in session.warnings), session.warnings
    outside = write(tmp_path, "out.yaml", "people: false\nstart: [500, 500, 0]\n")
    session = Session(outside)
    assert any(w.startswith(f"{outside}:2: field 'start': the robot starts at (500, 500), "
                            f"outside the map (254 x 174 cells of 0.05 m from (-0.35, -0.35))")
               for w in session.warnings), session.warnings
    session.step(0.1)  # it runs on
    assert Session(paths.SCENARIOS / "lab.yaml").warnings == []


# --- world files ---------------------------------------------------------------------------

WORLD_HEAD = ("name: w\nstart_pose: {x: 1.0, y: 1.0}\nobjects:\n"
              "  - {kind: wall, points: [[0, 0], [4, 0], [4, 4], [0, 4]], closed: true}\n")


@pytest.mark.parametrize("tail, line, message", [
    ("  - {kind: box, center: [.nan, 2], size: [1, 1]}\n", 5,
     "objects[1] (box): field 'center': expected a point [x, y] of 2 numbers, got [nan, 2]"),
    ("  - {kind: box, center: [1e300, 2], size: [1, 1]}\n", 5,
     "objects[1] (box): field 'center': expected a point [x, y] within ±10000 m, got [1e+300, 2]"),
    ("  - {kind: box, center: [2, 2], size: [1, .inf]}\n", 5,
     "objects[1] (box): field 'size': expected a size [sx, sy] of 2 numbers > 0, got [1, inf]"),
    ("  - {kind: box, center: [2, 2], size: [1, 1], height: 1e9}\n", 5,
     "objects[1] (box): field 'height': expected at most 100, got 1000000000.0"),
    ("  - {kind: box, center: [2, 2], size: [1, 1], yaw_deg: .nan}\n", 5,
     "objects[1] (box): field 'yaw_deg': expected a number, got nan"),
    ("people:\n  - {name: p, waypoints: [[1, 3], [3, 3]], speed: 1e6}\n", 6,
     "people[0]: field 'speed': expected at most 10, got 1000000.0"),
])
def test_world_numbers_are_finite_and_sane(tmp_path: Path, tail: str, line: int, message: str) -> None:
    path = write(tmp_path, "w.yaml", WORLD_HEAD + tail)
    refused(WorldError, lambda: load_world(path), f"{path}:{line}: {message}", seconds=1.0)


def test_world_object_count_is_bounded_and_a_large_world_loads_fast(tmp_path: Path) -> None:
    boxes = "".join(f"  - {{kind: box, center: [{2 + (i % 40) * 5}, {2 + (i // 40) * 5}], "
                    f"size: [0.5, 0.5]}}\n" for i in range(2000))
    wall = "  - {kind: wall, points: [[-1, -1], [300, -1], [300, 300], [-1, 300]], closed: true}\n"
    head = "name: big\nstart_pose: {x: 0.5, y: 0.5}\nobjects:\n"
    too_many = write(tmp_path, "many.yaml", head + wall + boxes)
    refused(WorldError, lambda: load_world(too_many),
            f"{too_many}:3: world: field 'objects': expected at most 2000 objects, got '2001 objects'",
            seconds=3.0, traced_mb=100.0)
    fine = write(tmp_path, "fine.yaml", head + wall + "".join(boxes.splitlines(True)[:1999]))
    with bounded(seconds=8.0, traced_mb=150.0):
        world = load_world(fine)
        assert len(world.segments()) >= 4 * 1999
    big_map = write(tmp_path, "m.yaml", head + "  - {kind: wall, points: [[-9000, 0], [9000, 0]]}\n")
    refused(WorldError, lambda: load_world(big_map).to_occupancy_grid(0.05),
            f"{big_map}: a map of this world at 0.05 m would need", f"limited to {MAX_MAP_CELLS} cells",
            seconds=1.0)


# --- maps -----------------------------------------------------------------------------------

MAP_YAML = ("image: {image}\nresolution: {resolution}\norigin: [{x}, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def map_yaml(tmp_path: Path, image: str = "m.pgm", resolution: str = "0.05", x: str = "0.0") -> Path:
    return write(tmp_path, "m.yaml", MAP_YAML.format(image=image, resolution=resolution, x=x))


def pgm_header(tmp_path: Path, width: int, height: int, name: str = "m.pgm") -> Path:
    """A PGM whose header claims width x height, with only a few pixels after it."""
    return write(tmp_path, name, f"P5\n{width} {height}\n255\n".encode() + b"\xfe" * 1024)


def png_header(tmp_path: Path, width: int, height: int, name: str = "m.png") -> Path:
    """A PNG whose IHDR claims width x height (8-bit grey), with one tiny IDAT chunk."""
    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    body = chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + chunk(b"IEND", b"")
    return write(tmp_path, name, b"\x89PNG\r\n\x1a\n" + body)


@pytest.mark.parametrize("make, name", [(pgm_header, "m.pgm"), (png_header, "m.png")])
def test_huge_map_images_are_refused_from_the_header(tmp_path: Path, make, name: str) -> None:
    image = make(tmp_path, 9400, 9400, name)
    path = map_yaml(tmp_path, image=name)
    message = refused(MapError, lambda: load_map(path), seconds=1.0, traced_mb=5.0)
    assert message == (f"{path}:1: field 'image': {image} is 9400 x 9400 = 88360000 pixels; a map "
                       f"may have at most {MAX_MAP_CELLS} cells (2048 x 2048)")
    # past twice PIL's own limit, PIL refuses to open it: we say so, with its pixel count
    image = make(tmp_path, 20000, 20000, name)
    message = refused(MapError, lambda: load_map(path), seconds=1.0, traced_mb=5.0)
    assert message.startswith(f"{path}:1: field 'image': {image} is far too large (Image size "
                              f"(400000000 pixels) exceeds limit")
    assert message.endswith(f"; a map may have at most {MAX_MAP_CELLS} cells (2048 x 2048)")


def test_maps_at_the_limit_load_and_one_row_more_does_not(tmp_path: Path) -> None:
    Image.fromarray(np.full((2048, 2048), 254, np.uint8)).save(tmp_path / "m.pgm")
    with bounded(seconds=6.0, traced_mb=200.0, rss_mb=400.0):
        grid = load_map(map_yaml(tmp_path))
    assert (grid.info.width, grid.info.height) == (2048, 2048)
    Image.fromarray(np.full((2049, 2048), 254, np.uint8)).save(tmp_path / "m.pgm")
    path = map_yaml(tmp_path)
    message = refused(MapError, lambda: load_map(path), seconds=1.0, traced_mb=5.0)
    assert message == (f"{path}:1: field 'image': {tmp_path / 'm.pgm'} is 2048 x 2049 = 4196352 "
                       f"pixels; a map may have at most 4194304 cells (2048 x 2048)")


@pytest.mark.parametrize("resolution, x, line, message", [
    ("1e-9", "0.0", 2, "field 'resolution': expected 0.001 to 100 metres per cell, got 1e-09"),
    ("1.0e300", "0.0", 2, "field 'resolution': expected 0.001 to 100 metres per cell, got 1e+300"),
    (".nan", "0.0", 2, "field 'resolution': expected a finite number, got nan"),
    ("0.05", ".nan", 3, "field 'origin[0]' (x): expected a finite number within ±100000 m, got nan"),
    ("0.05", "-.inf", 3, "field 'origin[0]' (x): expected a finite number within ±100000 m, got -inf"),
])
def test_map_yaml_fields_are_checked_with_file_line_field(tmp_path: Path, resolution: str, x: str,
                                                         line: int, message: str) -> None:
    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp_path / "m.pgm")
    path = map_yaml(tmp_path, resolution=resolution, x=x)
    refused(MapError, lambda: load_map(path), f"{path}:{line}: {message}", seconds=1.0)
    scenario = write(tmp_path, "s.yaml", f"map: {path}\n")
    refused(MapError, lambda: Session(scenario), f"{path}:{line}: {message}", seconds=2.0)


def test_the_lab_and_test_maps_still_load() -> None:
    grid = load_map(LAB_MAP)
    assert (grid.info.width, grid.info.height) == (254, 174)
    assert read_map_yaml(LAB_MAP)["resolution"] == 0.05


# --- costmaps -------------------------------------------------------------------------------

def nav2_params_with(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = NAV2_PARAMS.read_text()
    assert text.count(old) >= count
    return write(tmp_path, "nav2.yaml", text.replace(old, new, count))


@pytest.mark.parametrize("old, new, parts", [
    ("      width: 3\n", "      width: 100000\n",
     ["node '/local_costmap/local_costmap': parameter 'width': 'width' 100000 m x 'height' 3 m at "
      "'resolution' 0.05 m is 2000000 x 60 = 120000000 cells; costmaps are limited to 4194304 cells "
      "(2048 x 2048)"]),
    ("      resolution: 0.05\n      footprint_padding: 0.01\n      plugins",
     "      resolution: 0.05\n      footprint_padding: 0.01\n      plugins", []),  # unchanged: loads
])
def test_costmap_sizes_are_refused_before_allocating(tmp_path: Path, old: str, new: str,
                                                     parts: list[str]) -> None:
    params = nav2_params_with(tmp_path, old, new)
    scenario = write(tmp_path, "s.yaml", f"people: false\nnav2_params: {params}\n")
    if not parts:
        Session(scenario).step(0.1)
        return
    refused(ValueError, lambda: Session(scenario), str(params), *parts, seconds=3.0, traced_mb=60.0)


def test_a_tiny_global_resolution_is_refused(tmp_path: Path) -> None:
    text = NAV2_PARAMS.read_text()
    head, tail = text.split("global_costmap:\n  global_costmap:", 1)
    tail = tail.replace("resolution: 0.05", "resolution: 1.0e-9", 1)
    params = write(tmp_path, "nav2.yaml", head + "global_costmap:\n  global_costmap:" + tail)
    scenario = write(tmp_path, "s.yaml", f"nav2_params: {params}\n")
    refused(ValueError, lambda: Session(scenario), f"{params}:",
            "node '/global_costmap/global_costmap': parameter 'resolution' could not be set: "
            "Parameter {resolution} doesn't comply with floating point range. (expected 0.001 to "
            "100.0, got 1e-09)", seconds=3.0, traced_mb=60.0)


def test_a_costmap_refuses_a_resize_over_the_limit_and_keeps_its_grid() -> None:
    costmap = Costmap2D(10, 10, 0.05)
    costmap.data[3, 4] = 200
    with bounded(seconds=1.0, traced_mb=5.0), pytest.raises(CostmapSizeError,
                                                           match=r"100000 x 100000 = 10000000000 cells"):
        costmap.resize(100_000, 100_000, 0.05, 0.0, 0.0)
    assert costmap.data.shape == (10, 10) and costmap.data[3, 4] == 200


def test_footprint_strings_go_through_the_bounded_reader() -> None:
    refused(ValueError, lambda: parse_footprint("&a [*a]", "nav2.yaml: local_costmap.footprint"),
            "nav2.yaml: local_costmap.footprint:1: YAML alias '*a' sits inside the node it names",
            seconds=1.0)
    refused(ValueError, lambda: parse_footprint(alias_bomb("k").replace("\n", ", ").join("{}"), "fp"),
            "fp:1: YAML alias", f"at most {MAX_ALIAS_NODES} nodes", seconds=1.0, traced_mb=10.0)
    refused(ValueError, lambda: parse_footprint("[[1e9, 0], [0, 1], [1, 1]]", "fp"),
            "fp: expected footprint points within 100 m of the robot, got [1000000000.0, 0.0]")


# --- URDF -----------------------------------------------------------------------------------

def urdf(tmp_path: Path, old: str, new: str, name: str = "robot.urdf") -> Path:
    text = P3DX.read_text()
    assert old in text, old
    (tmp_path / "meshes").mkdir(exist_ok=True)
    for mesh in (P3DX.parent / "meshes").iterdir():
        target = tmp_path / "meshes" / mesh.name
        if not target.exists():
            target.symlink_to(mesh)
    path = write(tmp_path, name, text.replace(old, new, 1))
    return path


def line_of(path: Path, needle: str) -> int:
    return next(i for i, l in enumerate(path.read_text().splitlines(), 1) if needle in l)


CYCLE = ('<link name="a"/><link name="b"/>\n'
         '<joint name="a_to_b" type="fixed"><parent link="a"/><child link="b"/></joint>\n'
         '<joint name="b_to_a" type="fixed"><parent link="b"/><child link="a"/></joint>\n</robot>')


def test_urdf_fixed_joint_cycles_are_refused_fast(tmp_path: Path) -> None:
    path = urdf(tmp_path, "</robot>", CYCLE)
    a_to_b, b_to_a = line_of(path, 'name="a_to_b"'), line_of(path, 'name="b_to_a"')
    refused(RobotDescriptionError, lambda: load_robot_description(path),
            f"{path}:{a_to_b}: joints 'a_to_b' (line {a_to_b}) -> 'b_to_a' (line {b_to_a}) form a "
            f"cycle (back to link 'b'); expected a tree of links and joints", seconds=1.0)
    back = urdf(tmp_path, "</robot>", '<joint name="back" type="fixed"><parent link="laser"/>'
                '<child link="base_link"/></joint></robot>', "back.urdf")
    back_line = line_of(back, 'name="back"')
    refused(RobotDescriptionError, lambda: load_robot_description(back),
            f"{back}:{back_line}: joint 'back' makes link 'base_link' the child of a second joint "
            f"(the first is 'base_footprint_joint', line 38)", seconds=1.0)
    scenario = write(tmp_path, "s.yaml", f"robot: {path}\n")
    refused(RobotDescriptionError, lambda: Session(scenario), str(path), "form a cycle", seconds=3.0)


@pytest.mark.parametrize("old, new, needle, message", [
    ('<cylinder radius="0.0975" length="0.05"/>', '<cylinder radius="0" length="0.05"/>',
     'radius="0" ', "link 'left_wheel': <cylinder radius=\"0\">: expected 1 number, finite and > 0"),
    ('<cylinder radius="0.0975" length="0.05"/>', '<cylinder radius="-0.1" length="0.05"/>',
     'radius="-0.1"', "link 'left_wheel': <cylinder radius=\"-0.1\">: expected 1 number, finite and > 0"),
    ('<cylinder radius="0.0975" length="0.05"/>', '<cylinder radius="nan" length="0.05"/>',
     'radius="nan"', "link 'left_wheel': <cylinder radius=\"nan\">: expected 1 number, finite and > 0"),
    ('<origin xyz="0.12 0 0.30"', '<origin xyz="inf 0 0.30"', 'xyz="inf',
     "joint 'laser_joint': <origin xyz=\"inf 0 0.30\">: expected 3 numbers, finite, within ±1000 m"),
    ('<origin xyz="0 0.165 0.0975"', '<origin xyz="0 -0.165 0.0975"', 'name="left_wheel_joint"',
     "wheel joints 'left_wheel_joint' and 'right_wheel_joint' (line {right_wheel_joint}) are 0 m apart in "
     "base_link; expected a wheel separation of at least 0.01 m"),
])
def test_urdf_numbers_are_checked_naming_link_or_joint(tmp_path: Path, old: str, new: str,
                                                       needle: str, message: str) -> None:
    path = urdf(tmp_path, old, new)
    line = line_of(path, needle)
    message = message.format(right_wheel_joint=line_of(path, 'name="right_wheel_joint"'))
    refused(RobotDescriptionError, lambda: load_robot_description(path), f"{path}:{line}: {message}",
            seconds=2.0)
    scenario = write(tmp_path, "s.yaml", f"robot: {path}\n")
    refused(RobotDescriptionError, lambda: Session(scenario), f"{path}:{line}: ", seconds=3.0)


def test_urdf_size_is_bounded(tmp_path: Path) -> None:
    path = urdf(tmp_path, "</robot>", "<!--" + "x" * (4 * MB) + "--></robot>")
    refused(RobotDescriptionError, lambda: load_robot_description(path),
            f"{path}: larger than {4 * MB} bytes; a URDF may be at most 4 MiB", seconds=1.0,
            traced_mb=20.0)


# --- a running session keeps what it has ---------------------------------------------------

def test_a_refused_parameter_file_leaves_the_running_values(tmp_path: Path) -> None:
    from core.parameters.node_parameters import NodeParameters
    from core.parameters.rcl_interfaces import ParameterDescriptor
    from core.parameters.registry import ParameterRegistry

    registry = ParameterRegistry()
    node = registry.add(NodeParameters("/amcl"))
    node.declare_parameter("max_particles", 2000, ParameterDescriptor(name="max_particles"))
    bomb = write(tmp_path, "p.yaml", "amcl:\n  ros__parameters:\n    max_particles: 10\n"
                 + alias_bomb("x").replace("\n", "\n    ").join(["    ", ""]))
    refused(ParamsError, lambda: registry.load_file(bomb), f"{bomb}:", "YAML alias", seconds=2.0)
    assert node.get_parameter("max_particles") == 2000
    session = Session(Scenario(people=False))
    session.step(0.1)
    refused(ParamsError, lambda: load_params(bomb), str(bomb), seconds=2.0)
    session.step(0.1)  # the session steps on, its map untouched
    assert session.map is not None and session.map.info.width == 254


# --- fuzzing: every input either loads or raises our error type -----------------------------

YAML_TOKENS = st.sampled_from([
    "a", "b", "x", "name", "start", "world", "map", "seed", "objects", "kind", "wall", "image",
    "resolution", "origin", "ros__parameters", "amcl", "/**", ":", ": ", "- ", "[", "]", "{", "}",
    ",", "\n", "\n  ", "\n    ", "&a ", "*a", "&b ", "*b", "<<: ", "!!str ", "!!int ", "!!float ",
    "!!binary ", "!!set ", "!!python/object:os.system ", "? ", "'", '"', "#", "---\n", "...\n",
    "0", "1", "-1", "1e3", "1.0e300", ".nan", ".inf", "-.inf", "1e-9", "0x1F", "0o17", "1_000",
    "1:30", "true", "null", "~", "\t", "\x00", "\ufeff", "é", "|\n  ", ">\n  ", "%YAML 1.1\n",
])
YAML_TEXT = st.one_of(st.lists(YAML_TOKENS, max_size=40).map("".join), st.text(max_size=120))


def loads_or_refuses(load: Callable[[Path], object], path: Path) -> None:
    try:
        load(path)
    except ValueError as exc:
        assert str(path) in str(exc), f"{type(exc).__name__} without the file name: {exc}"


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("fuzz")
    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(directory / "m.pgm")
    return directory


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=YAML_TEXT, kind=st.sampled_from(["scenario", "params", "world", "map"]))
def test_fuzz_yaml_loaders(fuzz_dir: Path, text: str, kind: str) -> None:
    load = {"scenario": load_scenario, "params": load_params, "world": load_world,
            "map": load_map}[kind]
    path = fuzz_dir / f"fuzz_{kind}.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    start = time.monotonic()
    loads_or_refuses(load, path)
    assert time.monotonic() - start < 2.0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.lists(YAML_TOKENS, max_size=30).map("".join))
def test_fuzz_yaml_reader_raises_only_our_error(text: str) -> None:
    try:
        parse_yaml(text, "fuzz.yaml", [])
    except YamlFileError as exc:
        assert str(exc).startswith("fuzz.yaml")


PGM_MAGIC = st.sampled_from([b"P5", b"P2", b"P4", b"P6", b"P1", b"P7", b"PX", b""])


@st.composite
def pgm_bytes(draw: st.DrawFn) -> bytes:
    if draw(st.booleans()):
        return draw(st.binary(max_size=200))
    width = draw(st.one_of(st.integers(0, 40), st.integers(0, 10**6), st.just(2**31)))
    height = draw(st.one_of(st.integers(0, 40), st.integers(0, 10**6)))
    maxval = draw(st.sampled_from([1, 255, 256, 65535, 65536, 0]))
    head = draw(PGM_MAGIC) + f"\n{width} {height}\n{maxval}\n".encode()
    return head + draw(st.binary(max_size=2000))


@pytest.mark.filterwarnings("ignore::PIL.Image.DecompressionBombWarning")  # refused by us anyway
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=pgm_bytes(), mode=st.sampled_from(["trinary", "scale", "raw"]))
def test_fuzz_map_images(fuzz_dir: Path, data: bytes, mode: str) -> None:
    (fuzz_dir / "f.pgm").write_bytes(data)
    path = write(fuzz_dir, "f.yaml", MAP_YAML.format(image="f.pgm", resolution="0.05", x="0.0")
                 + f"mode: {mode}\n")
    start = time.monotonic()
    loads_or_refuses(load_map, path)
    assert time.monotonic() - start < 2.0
