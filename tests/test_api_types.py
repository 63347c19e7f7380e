"""The library's entry points name an argument of the wrong type with the project's own
errors, where a file name for a loaded object raised an AttributeError deep inside."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from conftest import SMALL_SURFACE, sample_pattern
from extraction import Surface, extract_pattern, load_demonstration
from extraction.errors import InvalidInput
from planner import batch
from planner.batch.jobs import JobsFileError
from planner.errors import InvalidConfig
from planner.export.run import run_export
from planner.pipeline import PlanOptions, plan_pattern

SAMPLES = resources.files("extraction.samples")


@pytest.mark.parametrize(
    "args,field",
    [
        (("sponge.csv",), "demo"),
        ((None, "training.yaml"), "surface"),
        ((None, None, {"contact_height": 0.01}), "params"),
    ],
)
def test_extract_pattern_names_an_argument_of_the_wrong_type(args, field):
    demo = load_demonstration(SAMPLES / "sponge.csv")
    args = tuple(demo if (i == 0 and a is None) else a for i, a in enumerate(args))
    with pytest.raises(InvalidInput, match=f"field '{field}'.*expected a"):
        extract_pattern(*args)


@pytest.mark.parametrize(
    "args,field",
    [
        (("sponge.pattern.json", SMALL_SURFACE), "pattern"),
        ((None, "table.yaml"), "surface"),
        ((None, SMALL_SURFACE, {"tool": "sponge"}), "options"),
    ],
)
def test_plan_pattern_names_an_argument_of_the_wrong_type(args, field):
    args = tuple(sample_pattern("sponge") if a is None else a for a in args)
    with pytest.raises(InvalidConfig, match=f"field '{field}'.*expected a"):
        plan_pattern(*args)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"base_pose": "0,0,0"}, "base_pose"),
        ({"base_pose": (0.0, 0.0)}, "base_pose"),
        ({"base_pose": (0.0, 0.0, float("nan"))}, "base_pose"),
        ({"base_pose": (0.0, True, 0.0)}, "base_pose"),
        ({"torso": "0.1"}, "torso"),
        ({"torso": float("inf")}, "torso"),
        ({"tool": 3}, "tool"),
        ({"robot": 3}, "robot"),
        ({"tiling": {}}, "tiling"),
        ({"ik": {}}, "ik"),
        ({"timing": {}}, "timing"),
        ({"smoothing": True}, "smoothing"),
    ],
)
def test_plan_options_name_an_option_of_the_wrong_type(kwargs, field):
    """Before, all but ``timing`` were accepted, and a string base pose failed later with
    a ValueError from ``float(",")``."""
    with pytest.raises(InvalidConfig) as info:
        PlanOptions(**kwargs)
    assert info.value.field == field
    assert type(kwargs[field]).__name__ in str(info.value)


def test_plan_options_take_numpy_numbers_and_paths():
    options = PlanOptions(
        robot=Path("robots/pr2.yaml"),
        torso=np.float32(0.1),
        base_pose=np.array([0.0, 0.1, 0.2]),
        rate=np.int64(200),  # refused as "got 200" before
    )
    assert options.torso == np.float32(0.1)
    assert PlanOptions(rate=np.float32(50.0)).rate == 50.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"size": "12", "origin": (0, 0, 0)}, "size"),  # float("1"), float("2") passed
        ({"size": (0.3, True), "origin": (0, 0, 0)}, "size"),
        ({"size": (0.3, 0.3), "origin": "0,0,0"}, "origin"),  # a ValueError before
        ({"size": (0.3, 0.3), "origin": (0, 0, 0), "yaw": "0"}, "yaw"),
        ({"size": (0.3, 0.3), "origin": (0, 0, 0), "yaw": None}, "yaw"),
        ({"size": (0.3, 0.3), "origin": (0, 0, 0), "normal": "001"}, "normal"),
    ],
)
def test_surface_names_a_field_of_the_wrong_type(kwargs, field):
    with pytest.raises(InvalidInput) as info:
        Surface(**kwargs)
    assert info.value.field == field


def test_surface_takes_numpy_numbers():
    s = Surface(size=np.array([0.3, 0.2]), origin=[np.float32(0.5), 0, np.int64(1)], yaw=np.pi)
    assert s.size == (0.3, 0.2) and s.origin == (0.5, 0.0, 1.0) and s.yaw == np.pi


@pytest.mark.parametrize(
    "jobs, outdir, error, words",
    [
        (3, "out", JobsFileError, "got int"),
        ([{"id": "a"}, 3], "out", JobsFileError, "job 1 is of type int"),
        ([], 3, InvalidConfig, "must be a path, got int"),  # a TypeError from Path(3) before
        ([], "file.txt", InvalidConfig, "is not a folder"),
    ],
)
def test_batch_run_names_an_argument_of_the_wrong_type(tmp_path, jobs, outdir, error, words):
    (tmp_path / "file.txt").write_text("x")
    outdir = tmp_path / outdir if isinstance(outdir, str) else outdir
    with pytest.raises(error, match=words):
        batch.run(jobs, outdir, progress=False)
    assert not (tmp_path / "out").exists()


def test_batch_run_takes_a_mapping_laid_out_as_a_jobs_file(tmp_path):
    """The parsed YAML of a jobs file (before: a ValueError from ``dict``)."""
    with pytest.raises(JobsFileError, match="job 'a', field 'demo'"):
        batch.run({"jobs": [{"id": "a"}]}, tmp_path / "out", progress=False)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"plan": 3, "goal": "g.yaml"}, "plan must be a path, got int"),
        ({"plan": "p.json", "goal": 3}, "--goal must be a path, got int"),
        ({"plan": "p.json", "ros2_bag": "b", "topic": 3}, "--topic must be a topic name"),
    ],
)
def test_run_export_names_an_argument_of_the_wrong_type(tmp_path, monkeypatch, kwargs, words):
    """Before: a TypeError from ``Path(3)``, an AttributeError from ``3.startswith``."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidConfig, match=words):
        run_export(**kwargs)
    assert list(tmp_path.iterdir()) == []


def test_the_demo_says_how_to_recheck_a_robot_files_plans():
    """The demo's "Re-check a plan with: cleanplan check <surface>.plan.json" exited 2 for
    a robot file (its plans name a robot the check does not bundle)."""
    from planner.demo import robot_flag

    assert robot_flag(None) == "" and robot_flag("panda") == ""
    assert robot_flag("arms/my arm.yaml") == " --robot 'arms/my arm.yaml'"


def test_constructors_copy_the_callers_arrays():
    """Demonstration, CleaningPattern and SurfacePath keep copies: the caller's arrays stay
    writable and later changes to them do not reach the object (before: they were made
    read-only, and a changed extras column changed what extract_pattern returned)."""
    import numpy as np

    from conftest import sample_pattern
    from extraction import CleaningPattern, Demonstration
    from planner.path import SurfacePath

    t, pos = np.arange(3.0), np.zeros((3, 3))
    ori, force = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), np.ones(3)
    demo = Demonstration(t, pos, ori, extras={"force": force})
    pos += 0.001  # still the caller's, writable
    force[:] = 0.0
    assert demo.position.max() == 0.0 and demo.extras["force"].tolist() == [1.0, 1.0, 1.0]
    assert not demo.position.flags.writeable and not demo.extras["force"].flags.writeable
    p = sample_pattern("sponge")
    points = np.array(p.points)
    copy = CleaningPattern(**{**p.__dict__, "points": points})
    points[0, 0] = 99.0
    assert copy.points[0, 0] != 99.0
    contact, stroke = np.ones(3, bool), np.zeros(3, int)
    path = SurfacePath(pos, ori, contact, stroke)
    pos[0, 0] = 5.0
    contact[0] = False
    assert path.position[0, 0] != 5.0 and bool(path.contact[0])


def test_constructor_shapes_raise_the_packages_errors():
    import numpy as np
    import pytest

    from extraction import Demonstration, InvalidInput
    from planner.errors import InvalidConfig, PlanningError
    from planner.path import SurfacePath

    with pytest.raises(InvalidInput, match="Demonstration shapes"):
        Demonstration(np.arange(3.0), np.zeros((2, 3)), np.zeros((3, 4)))
    with pytest.raises(InvalidInput, match="extra column 'force' has shape"):
        Demonstration(np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 4)), extras={"force": [1]})
    with pytest.raises(InvalidConfig, match="SurfacePath shapes") as info:
        SurfacePath(np.zeros((2, 3)), np.zeros((3, 4)), np.ones(3, bool), np.zeros(3, int))
    assert isinstance(info.value, PlanningError)


def test_plan_options_keep_their_own_base_pose():
    """A base_pose array changed after PlanOptions(...) does not change the options (before:
    the frozen options held the caller's array, and hash() and == failed)."""
    import numpy as np

    from planner.pipeline import PlanOptions

    pose = np.array([0.1, -0.2, 0.3])
    options = PlanOptions(base_pose=pose)
    pose[0] = 9.0
    assert options.base_pose == (0.1, -0.2, 0.3)
    assert hash(options) == hash(PlanOptions(base_pose=[0.1, -0.2, 0.3]))
    assert options == PlanOptions(base_pose=(0.1, -0.2, 0.3))


@pytest.mark.parametrize(
    ("kind", "field", "value", "words"),
    [
        ("extraction", "lift_min_height", "0.01", "must be a number"),
        ("extraction", "use_pca", "no", "must be true or false"),
        ("extraction", "min_strokes", 2.5, "must be a whole number"),
        ("extraction", "lift_min_height", True, "must be a number"),
        ("load", "min_samples", "10", "must be a whole number"),
        ("load", "bag_stamp", 1, "must be text"),
    ],
)
def test_extraction_params_name_a_value_of_the_wrong_kind(kind, field, value, words):
    """Before: a bare TypeError when compared (ExtractionParams), or accepted and failing
    in load_demonstration (LoadParams(min_samples="10"))."""
    import numpy as np

    from extraction import InvalidInput
    from extraction.params import ExtractionParams, LoadParams

    cls = ExtractionParams if kind == "extraction" else LoadParams
    with pytest.raises(InvalidInput, match=rf"field '{field}': {words}"):
        cls(**{field: value})
    assert cls(min_samples=np.int64(12)).min_samples == 12  # numpy numbers are numbers


def test_synthesize_run_reach_and_check_plan_name_a_wrong_argument(tmp_path):
    """Before: AttributeError / TypeError / UFuncTypeError from deep inside."""
    from conftest import SMALL_SURFACE, sample_pattern, small_sponge_plan
    from planner.check import check_plan
    from planner.errors import InvalidConfig
    from planner.reach import run_reach
    from planner.tiling import synthesize

    pattern = sample_pattern("sponge")
    for kwargs, field in (
        ({"target": "x.yaml"}, "target"),
        ({"params": {}}, "params"),
        ({"tool_width": "0.1"}, "tool_width"),
    ):
        args = {"pattern": pattern, "target": SMALL_SURFACE, **kwargs}
        with pytest.raises(InvalidConfig, match=f"field '{field}'"):
            synthesize(**args)
    with pytest.raises(InvalidConfig, match="field 'surface'"):
        run_reach({"size": [0.2, 0.2], "origin": [0.4, -0.3, 0.7]})
    with pytest.raises(InvalidConfig, match="field 'params'"):
        run_reach(SMALL_SURFACE, params={})
    plan = small_sponge_plan()
    for kwargs, field in (
        ({"tolerances": {}}, "tolerances"),
        ({"base": "0,0,0"}, "base"),
        ({"tool": 3}, "tool"),
    ):
        with pytest.raises(InvalidConfig, match=f"field '{field}'"):
            check_plan(plan, **kwargs)
    with pytest.raises(InvalidConfig, match="field 'plan'"):
        check_plan(42)
    # a Plan as plan_pattern returns it, and a Surface, are read as their files would be
    report = check_plan(plan, surface=SMALL_SURFACE)
    assert report.passed, report.failed


def test_batch_run_names_a_wrong_executor_progress_or_workers(tmp_path):
    """Before: ValueError or AttributeError; a numpy worker count was refused."""
    import numpy as np

    from planner.batch import run
    from planner.batch.executors import LocalPool
    from planner.errors import InvalidConfig

    for kwargs, field in (
        ({"executor": "bogus"}, "executor"),
        ({"executor": "dask"}, "scheduler"),
        ({"progress": "yes"}, "progress"),
    ):
        with pytest.raises(InvalidConfig, match=f"field '{field}'"):
            run([], tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()
    assert LocalPool(np.int64(2)).workers == 2
