"""``cleanplan view``: the 3D viewer in the browser, or its self-contained HTML page.

Heavy modules (viser, yourdfpy) are imported inside the command, so that
``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse

from .errors import EXIT_OK, UsageError
from .extraction_commands import loader_settings, refuse_topic_on_csv
from .output import eprint, write_json_stdout


def cmd_view(args: argparse.Namespace) -> int:
    from ..view import view

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port expects 0..65535, got {args.port}")
    if args.demo is None and (args.topic is not None or args.set):
        raise UsageError("--topic and --set read the demonstration: they go with --demo")
    refuse_topic_on_csv(args.demo or "", args.topic)
    session = view(
        args.input,
        port=args.port,
        host=args.host,
        html=args.html,
        robot=args.robot,
        demo=args.demo,
        progress=eprint,
        demo_topic=args.topic,
        load_params=loader_settings(args.set or [], "view"),
    )
    if session.html is not None:
        write_json_stdout({"html": str(session.html), "kind": session.kind})
    return EXIT_OK
