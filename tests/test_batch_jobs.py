"""Jobs file: parsing, defaults, matrix expansion and whole-file validation."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from planner.batch import JobsFileError, load_jobs, parse_jobs
from planner.batch.jobs import DEFAULT_RATE
from planner.errors import InvalidConfig
from test_batch_fakes import make_project


@pytest.fixture
def project(tmp_path: Path) -> Path:
    root = make_project(tmp_path / "proj", ["small", "large"], demo=True)
    (root / "robots").mkdir()
    from importlib import resources

    (root / "robots" / "pr2.yaml").write_text(
        (resources.files("planner.robots") / "pr2.yaml").read_text()
    )
    return root


#: The start of a one-job file, for the cases that add one key.
ONE = "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/small.yaml], "


def write(root: Path, text: str) -> Path:
    path = root / "jobs.yml"
    path.write_text(text)
    return path


def test_defaults_inherited_and_paths_resolve_against_the_file(project: Path) -> None:
    jobs = load_jobs(
        write(
            project,
            """
defaults: {robot: robots/pr2.yaml, rate: 50}
jobs:
  - id: a
    demo: sponge.csv
    training_surface: training.yaml
    surfaces: [tables/small.yaml, tables/large.yaml]
    tool: sponge
  - id: b
    pattern: sponge.pattern.json
    surfaces: [tables/small.yaml]
    rate: 200
    torso: 0.2
    bases: [0.1, 0.0, 0.05]
    figures: true
""",
        )
    )
    a, b = jobs
    assert a.demo == project / "sponge.csv" and a.pattern is None
    assert a.robot == project / "robots" / "pr2.yaml" and b.robot == a.robot
    assert a.surfaces == (project / "tables/small.yaml", project / "tables/large.yaml")
    assert a.stems == ("small", "large")
    assert a.rate == 50.0 and b.rate == 200.0
    assert a.bases == (None, None) and b.bases == ((0.1, 0.0, 0.05),)
    assert b.torso == 0.2 and b.figures and not a.figures
    assert b.tool is None


def test_rate_default_and_robot_optional(project: Path) -> None:
    (job,) = parse_jobs(
        {
            "jobs": [
                {"id": "x", "pattern": "sponge.pattern.json", "surfaces": ["tables/small.yaml"]}
            ]
        },
        project,
    )
    assert job.rate == DEFAULT_RATE and job.robot is None


def test_matrix_product_ids_from_values_in_file_order(project: Path) -> None:
    text = """
matrix:
  base: {demo: sponge.csv}
  tool: [sponge, scrubber]
  surfaces: [[tables/small.yaml], [tables/large.yaml]]
"""
    jobs = load_jobs(write(project, text))
    assert [j.id for j in jobs] == [
        "sponge-small",
        "sponge-large",
        "scrubber-small",
        "scrubber-large",
    ]
    assert [j.tool for j in jobs] == ["sponge", "sponge", "scrubber", "scrubber"]
    assert jobs[1].surfaces == (project / "tables/large.yaml",)
    assert [j.id for j in load_jobs(write(project, text))] == [j.id for j in jobs]  # deterministic


def test_matrix_with_prefix_lists_and_explicit_jobs(project: Path) -> None:
    jobs = load_jobs(
        write(
            project,
            """
defaults: {tool: sponge}
jobs:
  - {id: first, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}
matrix:
  base: {id: lab, pattern: sponge.pattern.json}
  surfaces: [[tables/small.yaml, tables/large.yaml]]
  rate: [100, 250.5]
""",
        )
    )
    assert [j.id for j in jobs] == ["first", "lab-small+large-100", "lab-small+large-250.5"]
    assert jobs[2].rate == 250.5 and jobs[2].tool == "sponge"


def test_matrix_ids_of_paths_with_one_stem_name_their_folders(project: Path) -> None:
    """``a/table.yaml`` and ``b/table.yaml`` both gave ``table`` (a duplicate id): colliding
    ids name as many parent folders as tell them apart; the others keep their ids."""
    for folder in ("a", "b", "x/c", "y/c"):
        (project / folder).mkdir(parents=True)
        (project / folder / "table.yaml").write_text((project / "tables/small.yaml").read_text())
    text = """
matrix:
  base: {pattern: sponge.pattern.json, tool: sponge}
  surfaces: [[a/table.yaml], [b/table.yaml], [tables/small.yaml], [x/c/table.yaml],
             [y/c/table.yaml], [a/table.yaml, tables/large.yaml]]
"""
    jobs = load_jobs(write(project, text))
    assert [j.id for j in jobs] == [
        "a-table",
        "b-table",
        "small",
        "x-c-table",
        "y-c-table",
        "table+large",
    ]
    assert jobs[1].surfaces == (project / "b/table.yaml",)


def test_matrix_ids_that_folders_cannot_tell_apart_get_a_suffix(project: Path) -> None:
    (project / "tables/small.yml").write_text((project / "tables/small.yaml").read_text())
    text = """
matrix:
  base: {pattern: sponge.pattern.json, tool: sponge}
  surfaces: [[tables/small.yaml], [tables/small.yml], [tables/large.yaml]]
"""
    assert [j.id for j in load_jobs(write(project, text))] == ["small", "small-2", "large"]


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/nope.yaml]}\n",
            "jobs.yml: job 'x', field 'surfaces': file not found: tables/nope.yaml",
        ),
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
            "  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/large.yaml]}\n",
            "job 'x', field 'id': duplicate id",
        ),
        (
            ONE + "speed: 2}\n",
            "job 'x', field 'speed': unknown key",
        ),
        (
            "jobs:\n  - {id: x, demo: sponge.csv, pattern: sponge.pattern.json,"
            " surfaces: [tables/small.yaml]}\n",
            "field 'demo': give exactly one of 'demo' and 'pattern'",
        ),
        ("jobs:\n  - {id: x, surfaces: [tables/small.yaml]}\n", "field 'demo': missing"),
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: tables/small.yaml}\n",
            "field 'surfaces': expected a list",
        ),
        ("jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: []}\n", "field 'surfaces'"),
        (
            ONE + "rate: fast}\n",
            "field 'rate': expected a finite number",
        ),
        (
            ONE + "rate: -1}\n",
            "field 'rate': must be > 0",
        ),
        # --rate's range, checked with the file, not when the job runs (it failed then)
        (
            ONE + "rate: 0.5}\n",
            "field 'rate': rate must be in [1, 10000] Hz, got 0.5",
        ),
        (
            ONE + "rate: 20000}\n",
            "field 'rate': rate must be in [1, 10000] Hz, got 20000",
        ),
        (
            ONE + "figures: 1}\n",
            "field 'figures': expected a bool",
        ),
        (
            ONE + "tool: mop}\n",
            "field 'tool': unknown tool 'mop'",
        ),
        (
            ONE + "bases: [[0, 0]]}\n",
            "field 'bases'",
        ),
        # the torso's URDF range and the base footprint, checked with the file as
        # `cleanplan plan` checks them (the job failed when it ran: exit 5)
        (
            ONE + "torso: 5}\n",
            "field 'torso': joint 'torso_lift_joint': 5.0 outside its URDF range [0.0, 0.31]",
        ),
        (
            ONE + "torso: -0.1}\n",
            "field 'torso': joint 'torso_lift_joint': -0.1 outside its URDF range",
        ),
        (
            ONE + "robot: panda, torso: 0.1}\n",
            "field 'torso': this robot names no torso_joint",
        ),
        (
            ONE + "bases: [0.5, -0.4, 0]}\n",
            "field 'bases': surface small.yaml: base pose [0.5, -0.4, 0.0]: the [0.67, 0.67] m "
            "base footprint overlaps the table under the surface",
        ),
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json,"
            " surfaces: [tables/small.yaml, tables/large.yaml], bases: [null, [0.5, -0.4, 0]]}\n",
            "field 'bases': surface large.yaml: base pose [0.5, -0.4, 0.0]",
        ),
        (
            "jobs:\n  - {id: ../x, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n",
            "field 'id'",
        ),
        (
            "jobs:\n  - {pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n",
            "job #0, field 'id'",
        ),
        (
            "jobs:\n  - {id: x, pattern: tables/small.yaml, surfaces: [tables/small.yaml]}\n",
            "field 'pattern'",
        ),
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [sponge.pattern.json]}\n",
            "field 'surfaces'",
        ),
        (
            "jobs:\n  - {id: x, pattern: sponge.pattern.json,"
            " surfaces: [tables/small.yaml, tables/small.yaml]}\n",
            "share the name 'small'",
        ),
        (
            ONE + "robot: tables/small.yaml}\n",
            "field 'robot'",
        ),
        ("defaults: {id: x}\njobs: []\n", "field 'defaults.id'"),
        (
            "jobs:\n  - {id: summary.csv, pattern: sponge.pattern.json,"
            " surfaces: [tables/small.yaml]}\n",
            "reserved",
        ),
        ("jobz: []\n", "unknown top-level key 'jobz'"),
        ("jobs: []\n", "no jobs"),
        ("jobs: [\n", "malformed YAML"),
        (
            "matrix:\n  base: {pattern: sponge.pattern.json}\n"
            "  surfaces: [[tables/small.yaml], [tables/small.yaml]]\n",
            "duplicate id",
        ),
        (
            "matrix:\n  base: {pattern: sponge.pattern.json}\n  tool: sponge\n",
            "expected a non-empty list",
        ),
        (ONE + "set: ik.reference_speed=0.1}\n", "field 'set': expected a list"),
        (ONE + "set: [ik.speed=0.1]}\n", "field 'set': unknown ik parameter 'speed'"),
        (ONE + "set: [ik.reference_speed=-1]}\n", "ik.reference_speed: must be a positive"),
        (ONE + "set: [timing.dt=0.001]}\n", "field 'set'"),
        (ONE + "set: [smoothing.max_iterations=3]}\n", "a batch does not smooth"),
        (ONE + "set: [reference_speed=0.1]}\n", "GROUP.NAME=VALUE"),
        (
            ONE + "set: [view.port=1]}\n",
            "expected GROUP.NAME=VALUE with GROUP one of tiling, ik, timing, load, got",
        ),
        (ONE + "set: [load.bag_stamp=log]}\n", "'load.bag_stamp=log' reads a demonstration"),
        (
            "jobs:\n  - {id: x, demo: sponge.csv, surfaces: [tables/small.yaml], "
            "set: [load.bag_stamp=clock]}\n",
            "load.bag_stamp",
        ),
    ],
)
def test_every_problem_is_exit_2_naming_job_and_field(
    project: Path, text: str, fragment: str
) -> None:
    with pytest.raises(JobsFileError) as info:
        load_jobs(write(project, text))
    assert isinstance(info.value, InvalidConfig) and info.value.exit_code == 2
    assert fragment in str(info.value)


def test_a_bad_job_anywhere_rejects_the_whole_file(project: Path) -> None:
    text = "jobs:\n" + "".join(
        f"  - {{id: j{k}, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}}\n"
        for k in range(5)
    )
    text += "  - {id: last, pattern: sponge.pattern.json, surfaces: [tables/gone.yaml]}\n"
    with pytest.raises(JobsFileError) as info:
        load_jobs(write(project, text))
    assert info.value.job == "'last'" and info.value.field == "surfaces"


def test_missing_jobs_file(tmp_path: Path) -> None:
    with pytest.raises(JobsFileError, match="file not found"):
        load_jobs(tmp_path / "none.yaml")


def test_a_default_base_on_the_table_is_refused_with_the_file(project: Path) -> None:
    """A job without ``bases`` stands at the robot file's base pose: a surface whose table
    it overlaps is refused before any work, as ``cleanplan plan`` refuses it."""
    (project / "tables" / "over.yaml").write_text("size: [0.5, 0.4]\norigin: [0.1, -0.2, 0.7]\n")
    with pytest.raises(JobsFileError) as info:
        load_jobs(
            write(
                project,
                "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/over.yaml]}\n",
            )
        )
    assert info.value.field == "bases"
    assert "surface over.yaml: the robot file's base pose [0.0, 0.0, 0.0]" in str(info.value)


def test_the_robot_model_is_built_once_per_robot_and_torso(project: Path, monkeypatch) -> None:
    """The placement checks share the models of one jobs file."""
    import planner.robot

    calls = []
    real = planner.robot.load_robot

    def counting(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    monkeypatch.setattr(planner.robot, "load_robot", counting)
    text = "jobs:\n" + "".join(
        f"  - {{id: j{k}, pattern: sponge.pattern.json, surfaces: [tables/small.yaml],"
        f" torso: {0.1 if k % 2 else 0.2}}}\n"
        for k in range(6)
    )
    assert len(load_jobs(write(project, text))) == 6
    assert len(calls) == 2


def test_a_jobs_set_reaches_the_plan_and_its_hash(project: Path, monkeypatch) -> None:
    """A slow arm needs ``ik.reference_speed`` lowered (``cleanplan plan --set``), which a
    jobs file could not give: its jobs failed (exit 5). ``set`` (a job's or the defaults')
    takes the same ``GROUP.NAME=VALUE`` strings; a job without it keeps its old hash."""
    from planner import pipeline
    from planner.batch.stages import PlanRequest, plan_stage

    text = (
        "defaults: {set: [ik.reference_speed=0.08]}\n"
        "jobs:\n"
        "  - {id: a, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
        "  - {id: b, pattern: sponge.pattern.json, surfaces: [tables/small.yaml], "
        "set: [timing.stroke_jerk=false, tiling.resample_step=0.01]}\n"
        "  - {id: c, pattern: sponge.pattern.json, surfaces: [tables/small.yaml], set: []}\n"
    )
    a, b, c = load_jobs(write(project, text))
    assert a.settings == ("ik.reference_speed=0.08",)
    assert b.settings == ("timing.stroke_jerk=false", "tiling.resample_step=0.01")
    assert c.settings == () and "set" not in c.options() and a.options()["set"] == list(a.settings)

    seen = []

    def capture(pattern, surface, options):
        seen.append(options)
        raise RuntimeError("stop")

    monkeypatch.setattr(pipeline, "plan_pattern", capture)
    request = PlanRequest(None, "sponge", None, 100.0, None, settings=b.settings)
    with pytest.raises(RuntimeError, match="stop"):
        plan_stage(None, None, request, project / "p.json", None)  # type: ignore[arg-type]
    (options,) = seen
    assert options.timing.stroke_jerk is False and options.tiling.resample_step == 0.01
    assert options.ik.reference_speed == pipeline.PlanOptions().ik.reference_speed


def test_matrix_ids_over_set_keep_the_values(project: Path) -> None:
    """Taken for paths, ``ik.reference_speed=0.1`` gave the id ``ik.reference_speed=0`` (its
    "stem"), and the next ones ``-2``, ``-3``: renamed folders when values were added."""
    text = (
        "matrix:\n  base: {pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
        "  set: [[ik.reference_speed=0.1], [ik.reference_speed=0.2, timing.stroke_jerk=false]]\n"
    )
    jobs = load_jobs(write(project, text))
    assert [j.id for j in jobs] == [
        "ik.reference_speed=0.1",
        "ik.reference_speed=0.2+timing.stroke_jerk=false",
    ]
    assert jobs[1].settings == ("ik.reference_speed=0.2", "timing.stroke_jerk=false")


def test_set_changes_the_hash_and_python_jobs_are_checked(project: Path) -> None:
    """A job's ``set`` is part of its hash (a resumed batch reruns it when it changes) and a
    job without it hashes as before ``set`` existed (its options hold no ``set`` key); a
    :class:`Job` built in Python with a bad setting is refused before anything runs (it
    failed at run time as an internal error); a generator of mappings is taken again."""
    import dataclasses

    from planner.batch.jobs import Job, jobs_from
    from planner.batch.resume import job_hash, read_inputs

    (plain,) = load_jobs(write(project, ONE + "}\n"))
    (tuned,) = load_jobs(write(project, ONE + "set: [' ik.reference_speed=0.1']}\n"))
    assert tuned.settings == ("ik.reference_speed=0.1",)  # the entry's spaces stripped
    inputs = read_inputs(plain)
    assert job_hash(plain, inputs, "v") != job_hash(tuned, inputs, "v")
    assert job_hash(plain, inputs, "v") == job_hash(
        dataclasses.replace(tuned, settings=()), inputs, "v"
    )
    with pytest.raises(JobsFileError, match="job 'x', field 'set'.*cannot parse 'fast'"):
        jobs_from([dataclasses.replace(plain, settings=("ik.reference_speed=fast",))])
    entry = {"id": "g", "pattern": "sponge.pattern.json", "surfaces": ["tables/small.yaml"]}
    (job,) = jobs_from((e for e in [entry]), project)
    assert isinstance(job, Job) and job.id == "g"
    with pytest.raises(JobsFileError, match="GROUP.NAME=VALUE, got 'ik.reference_speed'"):
        load_jobs(write(project, ONE + "set: [ik.reference_speed]}\n"))


def test_a_jobs_tiling_set_reaches_its_path_csv(project: Path, tmp_path: Path) -> None:
    """``set: [tiling.resample_step=0.01]`` changed the plan but not the job's
    ``<stem>.path.csv``, which formats.md says is the path the plan tiles."""
    from planner.batch import run
    from test_batch_fakes import FAST

    text = (
        "jobs:\n"
        "  - {id: a, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
        "  - {id: b, pattern: sponge.pattern.json, surfaces: [tables/small.yaml], "
        "set: [tiling.resample_step=0.01]}\n"
    )
    result = run(
        write(project, text), tmp_path / "out", executor="inline", progress=False, stages=FAST
    )
    assert result.exit_code == 0
    rows = {
        job: len((tmp_path / "out" / job / "small.path.csv").read_text().splitlines())
        for job in ("a", "b")
    }
    assert rows["b"] < 0.6 * rows["a"], rows  # 1 cm between waypoints instead of 5 mm


def test_a_jobs_load_set_reaches_its_demonstration(project: Path) -> None:
    """``set: [load.NAME=VALUE]`` sets the loader's checks of the job's demo (before: refused,
    with ``smoothing`` among the groups the refusal listed)."""
    from planner.batch.fields import load_params, plan_pairs
    from planner.batch.stages import extract_stage

    text = (
        "jobs:\n  - {id: x, demo: sponge.csv, surfaces: [tables/small.yaml], "
        "set: [load.min_samples=100000, ik.reference_speed=0.2]}\n"
    )
    (job,) = load_jobs(write(project, text))
    assert load_params(job.settings).min_samples == 100000
    assert plan_pairs(job.settings) == ["ik.reference_speed=0.2"]
    with pytest.raises(Exception, match="needs at least 100000"):
        extract_stage(job)  # the sample's 4039 rows are now too few


def test_python_built_jobs_are_checked_as_their_file_entries(project: Path) -> None:
    """Job objects get the checks a jobs file's entries get (before: an internal-error row,
    a FileNotFoundError out of run(), an AttributeError for str paths, or accepted)."""
    from planner.batch import Job
    from planner.batch.jobs import jobs_from

    pattern, table = project / "sponge.pattern.json", project / "tables" / "small.yaml"
    cases = [
        (Job(id="a", surfaces=(table,)), "field 'demo': missing: give 'demo' or 'pattern'"),
        (Job(id="b", surfaces=(), pattern=pattern), "field 'surfaces': expected a non-empty"),
        (Job(id="c", surfaces=(table,), pattern=project / "nope.json"), "file not found"),
        (
            Job(id="d", surfaces=(table,), pattern=pattern, demo=project / "sponge.csv"),
            "give exactly one of 'demo' and 'pattern'",
        ),
        (
            Job(id="e", surfaces=(table,), pattern=pattern, bases=((0, 0, 0), (1, 1, 1))),
            "field 'bases'",
        ),
        (Job(id="x\ny", surfaces=(table,), pattern=pattern), "field 'id': must be a folder name"),
    ]
    for job, words in cases:
        with pytest.raises(JobsFileError, match=re.escape(words)):
            jobs_from([job])
    (kept,) = jobs_from([Job(id="s", surfaces=(str(table),), pattern=str(pattern))])
    assert kept.surfaces == (table,) and kept.pattern == pattern  # str paths: Paths
    assert kept.bases == ()  # kept as given: the job's hash is what it was
