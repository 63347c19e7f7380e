"""``cleanplan export`` of a real multi-base plan (``cleanplan.multi_plan/1``): one trajectory
per segment, in order, with its base pose; read back exactly; checked from the bag."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from conftest import sample_pattern
from extraction import Surface
from planner.check import check_plan
from planner.cli import main
from planner.export import DEFAULT_TOPIC, read_plan_bag
from planner.pipeline import PlanOptions
from planner.reach.multi import multi_to_json, plan_multi
from planner.tiling import TilingParams
from test_export import KINDS, LOADER, assert_trajectory_matches, exact_ns, export

#: A 0.3 x 0.15 m surface cleaned from two base poses 0.4 m apart (1.2 s of planning): the
#: second base has the most joint-limit margin on the three near strokes and neither
#: reaches all of the far one, so each base plans a piece of it (from 0.35 to 0.45 m
#: apart both bases get a segment; 0.15 m apart, the second base took every stroke).
SURFACE = Surface(size=(0.3, 0.15), origin=(0.45, -0.45, 0.65), yaw=0.0)
BASES = [[0.0, 0.0, 0.0], [0.0, -0.4, 0.0]]


@functools.cache
def _multi_json() -> str:
    options = PlanOptions(tiling=TilingParams(resample_step=0.01))
    return multi_to_json(plan_multi(sample_pattern("sponge"), SURFACE, options, bases=BASES))


@pytest.fixture
def multi_file(tmp_path):
    path = tmp_path / "multi.json"
    path.write_text(_multi_json())
    data = json.loads(path.read_text())
    assert len(data["segments"]) == 2
    return path, data


@pytest.mark.parametrize("kind", KINDS)
def test_multi_bag_has_one_trajectory_per_segment_in_order(tmp_path, multi_file, kind):
    path, data = multi_file
    bag = export(path, kind, tmp_path / "bag")
    by_topic: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, log_ns, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(
                (log_ns, reader.deserialize(raw, conn.msgtype))
            )
    segments = data["segments"]
    starts = [0]
    for seg in segments[:-1]:
        last = seg["trajectory"]["points"][-1]["time_from_start"]
        starts.append(starts[-1] + exact_ns(last))
    assert [t for t, _ in by_topic[DEFAULT_TOPIC]] == starts
    for name in ("/cleanplan/contact", "/cleanplan/surface", "/cleanplan/base_pose"):
        assert [t for t, _ in by_topic[name]] == starts
    for k, seg in enumerate(segments):
        assert_trajectory_matches(by_topic[DEFAULT_TOPIC][k][1], seg["trajectory"])
        pose = by_topic["/cleanplan/base_pose"][k][1]
        assert [pose.x, pose.y, pose.theta] == seg["base_pose"] == BASES[k]
        flags = by_topic["/cleanplan/contact"][k][1].data.tolist()
        assert flags == [int(p["contact"]) for p in seg["trajectory"]["points"]]
        # the surface as seen from this segment's base (its frame_id): the world corner
        # (origin) moved into the frame of a base at (x, y, yaw)
        polygon = by_topic["/cleanplan/surface"][k][1]
        x, y, yaw = seg["base_pose"]
        ox, oy, oz = seg["trajectory"]["surface"]["origin"]
        c, s = math.cos(yaw), math.sin(yaw)
        corner = (c * (ox - x) + s * (oy - y), -s * (ox - x) + c * (oy - y), oz)
        got = polygon.polygon.points[0]
        assert (got.x, got.y, got.z) == pytest.approx(corner, abs=1e-6)
    assert BASES[0] != BASES[1]
    assert read_plan_bag(bag) == data


def test_multi_bag_check_gives_the_json_verdict(tmp_path, multi_file):
    path, _ = multi_file
    bag = export(path, "ros2-sqlite3", tmp_path / "bag")
    from_json = check_plan(path)
    assert from_json.passed and any(it.name.startswith("s1.") for it in from_json.items)
    from_bag = check_plan(read_plan_bag(bag))
    assert [(i.name, i.passed, i.value) for i in from_bag.items] == [
        (i.name, i.passed, i.value) for i in from_json.items
    ]


def test_multi_goal_is_one_document_per_segment(tmp_path, multi_file):
    path, data = multi_file
    goal = tmp_path / "goal.yaml"
    assert main(["export", str(path), "--goal", str(goal)]) == 0
    text = goal.read_text()
    docs = list(yaml.load_all(text, Loader=LOADER))
    assert len(docs) == len(data["segments"])
    for k, (doc, seg) in enumerate(zip(docs, data["segments"], strict=True)):
        assert f"# segment {k}: base pose x, y, yaw = " in text
        points = seg["trajectory"]["points"]
        assert len(doc["trajectory"]["points"]) == len(points)
        assert doc["trajectory"]["points"][-1]["positions"] == points[-1]["positions"]
        assert np.all(np.array([t["position"] for t in doc["path_tolerance"]]) > 0)
