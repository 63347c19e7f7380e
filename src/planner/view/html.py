"""The ``--html`` page: viser's scene recording played by viser's own bundled client.

The folder holds ``index.html`` (the client build shipped inside the viser package,
which inlines its scripts, styles and environment map), ``scene.viser`` (the recording:
the still scene, then the robot's pose every 1 / ``recording_rate`` seconds of plan
time, viser's ``StateSerializer`` format) and ``scene.js`` (the same recording, base64,
handed to the client as its embedded scene so that the page plays from ``file://``).
Nothing is fetched at view time. The page's own controls play, pause, seek and change
speed (viser's player: x0.5 to x8).

The folder is built beside its target and renamed into place; its parent folder must
exist (none is created). An existing target is replaced only when it is empty or exactly
a page written here before (:func:`is_page_folder`); any other folder, a file, a link or
a folder holding an input is refused before any work (:func:`check_page_target`), so
nothing else is ever deleted.
"""

from __future__ import annotations

import base64
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from extraction.io_atomic import hidden_prefix, probe_folder

from ..errors import InvalidConfig

#: Files of the page, in the order they are written.
PAGE_FILES = ("scene.viser", "scene.js", "index.html")


def client_html() -> str:
    """viser's bundled client page (one HTML file with its assets inlined)."""
    import viser

    path = Path(viser.__file__).parent / "client" / "build" / "index.html"
    if not path.is_file():
        raise InvalidConfig(f"the viser package has no client build at '{path}'")
    return path.read_text(encoding="utf-8")


def page_html(title: str) -> str:
    """``index.html``: the client, told to play the embedded scene of ``scene.js``."""
    from html import escape

    page = client_html()
    head_end = page.index("</head>")
    inject = '<script src="scene.js"></script>'
    page = page[:head_end] + inject + page[head_end:]
    return page.replace("<title>Viser</title>", f"<title>{escape(title)} - cleanplan</title>", 1)


def record(
    server,
    times: np.ndarray,
    pose: Callable[[float], object],
    *,
    progress: Callable[[str], None] | None = None,
) -> bytes:
    """A recording of the scene as it is now, then of ``pose(t)`` at every time of ``times``.

    Args:
        server: the viser server holding the scene.
        times: plan times of the frames, increasing, shape (F,) [s].
        pose: poses the scene at a time.
    """
    serializer = server.get_scene_serializer()
    previous = float(times[0]) if times.size else 0.0
    every = max(1, times.size // 10)
    for f, t in enumerate(times):
        serializer.insert_sleep(max(0.0, float(t) - previous))
        with server.atomic():  # one frame's messages together (and one wake-up of viser's loop)
            pose(float(t))  # the serializer records each message as it is queued
        previous = float(t)
        if progress and (f + 1) % every == 0:
            progress(f"view: recording frame {f + 1} of {times.size}")
    return serializer.serialize()


#: What ``scene.js`` starts with (how a page folder of this module is recognised).
SCENE_JS_PREFIX = b'window.__VISER_EMBED_DATA__="'
#: The script tag ``index.html`` carries (idem).
PAGE_SCRIPT = b'<script src="scene.js"></script>'
#: Why an existing folder is not replaced.
NOT_A_PAGE = (
    "is a folder that is not a page of 'cleanplan view' (it holds other files); "
    "give a new folder name, or remove it yourself"
)


def is_page_folder(folder: str | Path) -> bool:
    """True when ``folder`` holds nothing, or exactly a page this module wrote: the three
    :data:`PAGE_FILES` as regular files (no links, no other entry), ``scene.js`` starting
    with the embedded scene and ``index.html`` loading it. Only such a folder may be
    replaced: anything else in it would be lost."""
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return False
    if not entries:
        return True
    if sorted(e.name for e in entries) != sorted(PAGE_FILES):
        return False
    if not all(e.is_file(follow_symlinks=False) for e in entries):
        return False
    folder = Path(folder)
    try:
        with open(folder / "scene.js", "rb") as f:
            if f.read(len(SCENE_JS_PREFIX)) != SCENE_JS_PREFIX:
                return False
        return PAGE_SCRIPT in (folder / "index.html").read_bytes()
    except OSError:
        return False


def check_page_target(
    out: str | Path, *, option: str = "--html", inputs: tuple[str | Path, ...] = ()
) -> None:
    """Refuse a page folder ``out`` that cannot be written without losing anything, before
    any work: it must be a new folder, an empty one or a page written before
    (:func:`is_page_folder`), in an existing folder we can write in, not a link, and hold
    none of ``inputs``.

    Raises:
        InvalidConfig: one line naming ``option`` and ``out``.
    """
    text = str(out)
    out = Path(out)

    def refuse(message: str) -> InvalidConfig:
        return InvalidConfig(f"{option} {text}: {message}")

    if not text.strip():
        raise refuse("empty path; give a folder name")
    if out.name in ("", ".", ".."):
        raise refuse("give the name of the page folder to write, not '.', '..' or '/'")
    if out.is_symlink():
        raise refuse("is a symbolic link; give the path of a folder (the link would be replaced)")
    if out.exists() and not out.is_dir():
        raise refuse("exists and is not a folder; give a folder name (it would be replaced)")
    real = os.path.realpath(out)
    for given in inputs:
        if given is None or not os.path.exists(given):
            continue  # e.g. a bundled robot's name
        if os.path.commonpath([real, os.path.realpath(given)]) == real:
            raise refuse(f"holds the input {given}; it would be deleted")
    if out.is_dir() and not is_page_folder(out):
        raise refuse(NOT_A_PAGE)
    parent = out.parent
    if not parent.is_dir():
        raise refuse(f"folder {str(parent)!r} does not exist")
    problem = probe_folder(out)
    if problem is not None:
        raise refuse(f"cannot write in {str(parent)!r}: {problem}")


def write_page(recording: bytes, out: str | Path, title: str, *, option: str = "--html") -> Path:
    """Write the page folder ``out`` atomically (built beside it, then renamed). An
    existing ``out`` is replaced only when it is empty or a page written before
    (:func:`check_page_target`); nothing else is ever deleted.

    Returns:
        The path of ``index.html``.

    Raises:
        InvalidConfig: ``out`` may not be written (:func:`check_page_target`).
    """
    check_page_target(out, option=option)
    out = Path(out)
    staging = Path(tempfile.mkdtemp(prefix=hidden_prefix(out), suffix=".tmp", dir=out.parent))
    staging.chmod(0o755)
    try:
        (staging / "scene.viser").write_bytes(recording)
        encoded = base64.b64encode(recording).decode("ascii")
        (staging / "scene.js").write_text(
            f'window.__VISER_EMBED_DATA__="{encoded}";\n', encoding="ascii"
        )
        (staging / "index.html").write_text(page_html(title), encoding="utf-8")
        if out.exists() or out.is_symlink():
            _replace_page(staging, out, option)
        else:
            staging.rename(out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return out / "index.html"


def _replace_page(staging: Path, out: Path, option: str) -> None:
    """Move the old page ``out`` aside into a fresh hidden folder, check it is still only a
    page (else put it back and refuse), move ``staging`` into place, delete the old page."""
    holder = Path(tempfile.mkdtemp(prefix=hidden_prefix(out), suffix=".old", dir=out.parent))
    old = holder / "page"
    replaced = False
    try:
        if out.is_symlink() or not out.is_dir():
            raise InvalidConfig(f"{option} {out}: changed while the page was written")
        out.rename(old)
        try:
            if not is_page_folder(old):
                raise InvalidConfig(f"{option} {out}: {NOT_A_PAGE}")
            staging.rename(out)
            replaced = True
        finally:
            if not replaced:
                old.rename(out)  # put it back as it was
    finally:
        if replaced:
            shutil.rmtree(holder, ignore_errors=True)  # the old page only
        elif not old.exists():
            holder.rmdir()
