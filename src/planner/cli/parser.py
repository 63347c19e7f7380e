"""The argument parser of every ``cleanplan`` command: options, help texts and examples.

Usage errors of argparse are one line on stderr and exit 2 (:data:`EXIT_USAGE`).
Each subcommand's ``func`` default is its command function.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Sequence

from .chain_commands import cmd_batch, cmd_demo
from .errors import EXIT_USAGE
from .export_commands import cmd_export
from .extraction_commands import cmd_extract, cmd_score, cmd_synthesize
from .plan_commands import cmd_check, cmd_plan
from .reach_commands import cmd_reach
from .view_commands import cmd_view

#: Help of every --robot option.
ROBOT_HELP = "a bundled robot (pr2, panda, ur5) or a robot YAML file (default: pr2)"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit 2 (argparse's own code)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        words = self.prog.split()
        where = "cleanplan" if len(words) < 2 else f"cleanplan {words[-1]}"
        self.exit(EXIT_USAGE, f"{where}: error: {' '.join(message.split())}\n")


#: Options whose value is a comma-separated vector that may start with a minus sign
#: (``--base -0.5,0.3,0``), which argparse would otherwise take for an option.
VECTOR_OPTIONS = frozenset({"--base", "--bases", "--torso"})
_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)")


def join_vector_values(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--base -0.5,0.3,0`` joined into ``--base=-0.5,0.3,0`` (every option
    of :data:`VECTOR_OPTIONS` whose value starts with a minus sign and a digit)."""
    out: list[str] = []
    i = 0
    argv = list(argv)
    while i < len(argv):
        tok = argv[i]
        if tok in VECTOR_OPTIONS and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        if tok == "--":
            out.extend(argv[i:])
            break
        out.append(tok)
        i += 1
    return out


_EXAMPLES = {
    "extract": "example:\n  cleanplan extract demo.csv --surface training.yaml -o sponge.pattern.json --figure extract.png",
    "synthesize": "example:\n  cleanplan synthesize sponge.pattern.json --surface table.yaml -o table.path.csv --figure path.png",
    "score": "example:\n  cleanplan score demo.csv --surface training.yaml --tool sponge -o score.json --figure coverage.png",
    "plan": "example:\n  cleanplan plan sponge.pattern.json --surface table.yaml --tool sponge -o plan.json --csv plan.csv --figure plan.png",
    "check": "example:\n  cleanplan check plan.json\n"
    "  cleanplan check plan.json --robot pr2 --surface table.yaml --tool sponge -o report.json\n"
    "  cleanplan check --bag plan_bag",
    "export": "example:\n  cleanplan export plan.json --ros2-bag plan_bag --storage mcap\n"
    "  cleanplan export plan.json --ros1-bag plan.bag --topic /r_arm_controller/command\n"
    "  cleanplan export plan.json --goal goal.yaml",
    "reach": "example:\n  cleanplan reach --surface table.yaml --tool sponge --resolution 0.02 -o reach.json --figure reach.png\n"
    "  cleanplan reach --surface big-table.yaml --plan-bases -o bases.json --figure bases.png",
    "batch": "example:\n  cleanplan batch jobs.yaml -o results\n"
    "  cleanplan batch jobs.yaml -o results --scheduler tcp://scheduler-host:8786",
    "demo": "example:\n  cleanplan demo -o cleanplan-demo\n  cleanplan demo --robot panda -o panda-demo",
    "view": "example:\n  cleanplan view plan.json            # then open http://localhost:8080\n"
    "  cleanplan view plan.json --html plan-page   # plan-page/index.html, no Python needed\n"
    "  cleanplan view reach.json\n  cleanplan view pattern.json --demo demo.csv",
}


def _add_load_set(p: argparse.ArgumentParser, when: str) -> None:
    """``--set load.NAME=VALUE`` of a command that reads a demonstration and extracts
    nothing (``score``, ``view --demo``): the loader's checks only."""
    p.add_argument(
        "--set",
        action="append",
        metavar="load.NAME=VALUE",
        help=f"{when}a loader check of the demonstration (docs/parameters.md), e.g. "
        "load.bag_stamp=log for a bag with empty header stamps; repeatable",
    )


#: Every command, in the order ``cleanplan --help`` lists them (a test holds the two
#: equal).
COMMAND_NAMES = (
    "extract", "synthesize", "score", "plan", "check", "export", "batch", "reach", "demo", "view"
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``cleanplan`` command."""
    parser = _Parser(
        prog="cleanplan",
        description="Learn a surface-cleaning action from one demonstration and plan it on other surfaces.",
        epilog="Run 'cleanplan COMMAND --help' for a command's options and an example.",
    )
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of internal errors"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def add(
        name: str, func: Callable[[argparse.Namespace], int], help_: str
    ) -> argparse.ArgumentParser:
        p = sub.add_parser(
            name,
            help=help_,
            description=help_,
            epilog=_EXAMPLES[name],
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.set_defaults(func=func)
        p.add_argument(
            "--debug",
            action="store_true",
            default=argparse.SUPPRESS,  # keeps the global ``cleanplan --debug COMMAND``
            help="show the traceback of internal errors",
        )
        return p

    p = add(
        "extract",
        cmd_extract,
        "Extract the cleaning pattern from one demonstration (CSV or ROS bag).",
    )
    p.add_argument(
        "demo", help="demonstration: CSV (t,x,y,z,qx,qy,qz,qw), ROS 1 .bag or ROS 2 bag folder"
    )
    p.add_argument(
        "--surface", help="training surface YAML; estimated from the contact samples when absent"
    )
    p.add_argument(
        "--topic", help="geometry_msgs/PoseStamped topic of a bag (bags only: refused with a CSV)"
    )
    p.add_argument("-o", "--output", required=True, help="pattern JSON to write")
    p.add_argument("--figure", help="PNG: segmentation (paper Fig. 4) and pattern (Fig. 5)")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override an extraction threshold (see docs/parameters.md), or a loader check "
        "as load.NAME=VALUE (e.g. load.bag_stamp=log for a bag with empty header stamps); "
        "repeatable",
    )

    p = add(
        "synthesize",
        cmd_synthesize,
        "Tile a cleaning pattern over a target surface (paper Sec. III-F).",
    )
    p.add_argument("pattern", help="pattern JSON from 'cleanplan extract'")
    p.add_argument("--surface", required=True, help="target surface YAML")
    p.add_argument(
        "--tool",
        help="tool name from robots/tools.yaml; its footprint spaces the strokes as in plan "
        "(default: sponge or sweeper, by the pattern's class, as plan)",
    )
    p.add_argument("-o", "--output", required=True, help="path CSV to write")
    p.add_argument("--figure", help="PNG: the path on the target surface")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a tiling parameter (NAME=VALUE or tiling.NAME=VALUE); repeatable",
    )

    p = add(
        "score",
        cmd_score,
        "Simulated cleaning score of a demonstration or a path (paper Sec. IV-D).",
    )
    p.add_argument("input", help="demonstration (CSV / bag) or path CSV")
    p.add_argument("--surface", required=True, help="surface YAML to score on")
    p.add_argument("--tool", required=True, help="tool name from robots/tools.yaml")
    p.add_argument("--topic", help="PoseStamped topic when the input is a bag (refused with a CSV)")
    p.add_argument("-o", "--output", help="JSON file for the score")
    p.add_argument("--figure", help="PNG: coverage map with the 10 x 10 grid")
    _add_load_set(p, "")

    p = add(
        "plan",
        cmd_plan,
        "Plan an executable joint trajectory (PR2, Panda, UR5 or a robot YAML) that cleans a surface with a pattern.",
    )
    p.add_argument("pattern", help="pattern JSON from 'cleanplan extract'")
    p.add_argument("--surface", required=True, help="target surface YAML")
    p.add_argument("--robot", help=ROBOT_HELP)
    p.add_argument(
        "--tool",
        default=None,
        help="tool name (default: sponge or sweeper, by the pattern's class)",
    )
    p.add_argument("--torso", type=float, help="torso lift height [m] (default: the robot file's)")
    p.add_argument("--base", help="base pose x,y,yaw [m, m, rad] (default: the robot file's)")
    p.add_argument(
        "--bases",
        help="plan from several base poses: 'auto' (chosen to cover the surface) or "
        "'x,y,yaw;x,y,yaw;...'; writes a multi-segment plan",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=100.0,
        help="sample rate of the output [Hz] (default 100); the sample period is 1 / rate "
        "(--set timing.dt is refused)",
    )
    p.add_argument("-o", "--output", required=True, help="plan JSON to write")
    p.add_argument("--csv", help="also write the plan as CSV")
    p.add_argument(
        "--figure",
        help="PNG: joints against limits and the executed contact path (with --bases: a top "
        "view of the segments' contact paths and base poses)",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="print stage timings to stderr")
    p.add_argument(
        "--set",
        action="append",
        metavar="GROUP.NAME=VALUE",
        help="override a tiling., ik., timing. or (with --smooth) smoothing. parameter "
        "(docs/parameters.md), e.g. timing.stroke_jerk=true; repeatable",
    )
    p.add_argument(
        "--smooth",
        action="store_true",
        help="smooth each stroke's joint path with a CasADi NLP before timing "
        "(shorter strokes on looping patterns, ~0.2 s of planning per stroke)",
    )

    p = add(
        "check",
        cmd_check,
        "Independently verify a plan: FK replay, limits at 1 kHz, finite differences.",
    )
    p.add_argument("plan", nargs="?", help="plan JSON from 'cleanplan plan'")
    p.add_argument("--bag", help="check a bag written by 'cleanplan export' instead of a JSON")
    p.add_argument("--topic", help="the bag's JointTrajectory topic (when it has several)")
    p.add_argument(
        "--robot",
        help="the robot the plan must be for: a bundled name (pr2, panda, ur5) or a robot "
        "YAML; its limits, joints, URDF and SRDF are checked (default: the bundled robot "
        "the plan's robot.name names)",
    )
    p.add_argument(
        "--surface", help="surface YAML the plan must be for (default: the plan's own surface)"
    )
    p.add_argument(
        "--tool", help="tool name from robots/tools.yaml the plan must be for (default: tool.name)"
    )
    p.add_argument(
        "--base", help="base pose x,y,yaw [m, m, rad] the plan must be for (default: any)"
    )
    p.add_argument("-o", "--output", help="JSON file for the check report")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a tolerance (docs/parameters.md, CheckTolerances), e.g. tilt=0.03 or "
        "fd_velocity=relative=0.002,jerk_factor=3; repeatable",
    )

    p = add(
        "export",
        cmd_export,
        "Write a plan as a ROS 1 or ROS 2 bag of JointTrajectory, or a FollowJointTrajectory goal.",
    )
    p.add_argument("plan", help="plan JSON from 'cleanplan plan' (single or multi-base)")
    p.add_argument("--ros2-bag", metavar="DIR", help="ROS 2 bag folder to create")
    p.add_argument("--ros1-bag", metavar="FILE.bag", help="ROS 1 bag file to create")
    p.add_argument("--goal", metavar="FILE.yaml", help="FollowJointTrajectory goal YAML to create")
    p.add_argument(
        "--topic",
        help="trajectory topic of a bag (default /arm_controller/joint_trajectory)",
    )
    p.add_argument("--storage", help="ROS 2 bag storage: sqlite3 (default) or mcap")
    p.add_argument(
        "--path-tolerance",
        type=float,
        metavar="RAD",
        help="--goal: every joint's path tolerance [rad] instead of the plan's accuracy "
        "bounds (which a real arm's tracking breaks; 0: the controller's default)",
    )
    p.add_argument(
        "--goal-tolerance",
        type=float,
        metavar="RAD",
        help="--goal: every joint's goal tolerance [rad] (0: the controller's default)",
    )
    p.add_argument(
        "--goal-time",
        type=float,
        metavar="S",
        help="--goal: goal_time_tolerance [s] (default 0: the controller's default)",
    )

    p = add(
        "batch",
        cmd_batch,
        "Plan every job of a jobs file: in parallel, resumable, one folder per job.",
    )
    p.add_argument("jobs", help="jobs YAML (see docs/formats.md)")
    p.add_argument(
        "-o", "--output", required=True, help="output folder: <id>/ per job, summary.csv"
    )
    p.add_argument(
        "--workers", type=int, help="local worker processes (default: the number of cores)"
    )
    p.add_argument(
        "--scheduler", help="run on a Dask cluster at tcp://HOST:PORT (needs cleanplan[dask])"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="rerun the jobs that failed in an earlier run with the same inputs",
    )

    p = add(
        "reach",
        cmd_reach,
        "Map what the robot reaches on a surface; optionally choose base poses that cover it.",
    )
    p.add_argument("--surface", required=True, help="surface YAML")
    p.add_argument("--robot", help=ROBOT_HELP)
    p.add_argument("--tool", default="sponge", help="tool name (default sponge)")
    p.add_argument("--resolution", type=float, default=0.02, help="grid spacing [m] (default 0.02)")
    p.add_argument("--base", help="base pose x,y,yaw [m, m, rad] (default: the robot file's)")
    p.add_argument("--torso", help="torso height [m], or 'auto' for the one reaching most")
    p.add_argument(
        "--plan-bases", action="store_true", help="choose base poses that cover the surface"
    )
    p.add_argument("-o", "--output", required=True, help="reach JSON to write")
    p.add_argument("--figure", help="PNG: heat map with the robot's footprint")

    p = add("demo", cmd_demo, "Run the whole chain on the bundled sample demonstration.")
    p.add_argument(
        "-o",
        "--output",
        default="cleanplan-demo",
        help="output folder: new, empty or an earlier demo's (default ./cleanplan-demo)",
    )
    p.add_argument("--tool", default="sponge", help="which bundled sample to use (default sponge)")
    p.add_argument("--robot", help=ROBOT_HELP)

    p = add(
        "view",
        cmd_view,
        "Watch a plan (or a reach map, or a demonstration) in 3D in the browser.",
    )
    p.add_argument(
        "input", help="plan JSON (single or multi-base), reach JSON, or pattern JSON with --demo"
    )
    p.add_argument("--port", type=int, default=8080, help="port of the viewer (default 8080)")
    p.add_argument(
        "--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1; 0.0.0.0: all)"
    )
    p.add_argument(
        "--html",
        metavar="OUT",
        help="write a self-contained page folder OUT (index.html, scene.js, scene.viser) and exit",
    )
    p.add_argument(
        "--robot",
        help="a bundled robot (pr2, panda, ur5) or a robot YAML: the URDF drawn instead of the "
        "plan's, or the robot of a reach map (default: the robot the file names, else pr2)",
    )
    p.add_argument("--demo", help="demonstration CSV or bag shown with a pattern JSON")
    p.add_argument("--topic", help="with --demo: the bag's geometry_msgs/PoseStamped topic")
    _add_load_set(p, "with --demo: ")
    return parser
