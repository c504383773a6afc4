"""The working copy ``make lab`` opens: the book's chapters copied into a git-ignored folder (``lab/``).

    python tools/lab_workspace.py prepare lab          # what `make lab` runs before JupyterLab starts
    python tools/lab_workspace.py refresh lab [NAME]   # `make lab-refresh`: copies made afresh from book/

JupyterLab writes into every notebook it opens: outputs, execution counts and kernel metadata on each
(auto)save, checkpoints into ``.ipynb_checkpoints/``.  The chapters in ``book/`` are stored without
outputs (``tests/test_book.py``), so JupyterLab works on copies: ``make lab`` serves the workspace folder
only, and what a reader runs, edits and saves stays there.

Each copy's origin is recorded in ``<workspace>/.book-sources.json``: the hash of the ``book/`` file it was
copied from and of its cells' types and sources at that moment.  A copy whose cells still hash the same
has not been edited by its reader (outputs and metadata do not count), whatever JupyterLab saved into it:

- ``prepare`` copies every chapter that has no copy yet (a deleted copy comes back afresh) and replaces an
  unedited copy whose chapter in ``book/`` has changed since (its outputs go: they belonged to the old
  chapter); an edited copy is kept, with one line saying that the book has a newer version;
- ``refresh`` makes copies afresh from ``book/`` (every chapter, or those named): unedited ones at once, an
  edited one only when its reader answers yes (or ``--yes``); the edited copy is then kept in
  ``<workspace>/.replaced/`` under the time of the refresh, never deleted.

A file in the workspace that this script did not make counts as edited.

:func:`without_widget_state` is the server's pre-save hook (``make lab``: ``--ContentsManager.pre_save_hook``):
a widget lives in its kernel, so a notebook reopened after a restart cannot show the widget it saved
("Error displaying widget: model not found"); the hook saves a one-line note in place of each widget's
output and no widget state, so that reopening shows the note until the cell runs again.
"""

import argparse
import hashlib
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
RECORD = ".book-sources.json"
"""The file in the workspace that records where each copy came from."""
REPLACED = ".replaced"
"""Where ``refresh`` keeps an edited copy it replaces (hidden, as the record is, from JupyterLab's file browser)."""
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_NOTE = ("A live widget is not saved with the notebook: run this cell (or Run All) to show it again.")
"""What a widget's output is saved as (:func:`without_widget_state`)."""
README = """# Your working copy of the book

These notebooks are copies of the book's chapters (`book/` in the repository), made by `make lab`.
Run them, change their parameters, edit them: everything JupyterLab saves stays in this folder,
which git ignores; the chapters in `book/` are never touched.

- A chapter you have not edited is replaced by the book's newer version when there is one (its
  outputs go); a chapter you edited is kept, and `make lab` says when the book has a newer one.
- `make lab-refresh` makes every copy afresh from `book/` (`make lab-refresh CHAPTERS=05_explorer` one);
  it asks before replacing a chapter you edited and keeps your version in `.replaced/`.
- Delete a copy to get it afresh the next time `make lab` starts.

This file is rewritten by `make lab`.
"""


def chapters():
    """The book's notebooks, by file name."""
    return {path.name: path for path in sorted(BOOK.glob("*.ipynb"))}


def _digest(data):
    return hashlib.sha256(data).hexdigest()


def cells_digest(path):
    """Hash of a notebook's cell types and sources, or None if it is not a readable notebook: what a reader
    edits, not what running and saving it adds (outputs, execution counts, metadata)."""
    try:
        notebook = json.loads(Path(path).read_text(encoding="utf-8"))
        cells = [[cell["cell_type"], "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]]
                 for cell in notebook["cells"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return _digest(json.dumps(cells, ensure_ascii=False).encode())


def _load_record(workspace):
    try:
        record = json.loads((workspace / RECORD).read_text())
        return record if isinstance(record, dict) else {}
    except (OSError, ValueError):
        return {}


def _save_record(workspace, record):
    path = workspace / RECORD
    temporary = path.with_suffix(".tmp")
    temporary.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    temporary.replace(path)


def state(workspace, name, record):
    """One copy's state: "missing", "unedited" (its cells as copied) or "edited", and whether ``book/`` has
    changed since the copy was made (None for a file this script did not make, which counts as edited)."""
    copy, source = workspace / name, BOOK / name
    if not copy.exists():
        return "missing", True
    entry = record.get(name)
    if not isinstance(entry, dict):
        return "edited", None
    stale = entry.get("book") != _digest(source.read_bytes())
    return ("unedited" if cells_digest(copy) == entry.get("cells") else "edited"), stale


def copy_chapter(workspace, name, record):
    """Copy ``book/<name>`` into the workspace (atomically) and record its origin."""
    data = (BOOK / name).read_bytes()
    temporary = workspace / f".{name}.tmp"
    temporary.write_bytes(data)
    temporary.replace(workspace / name)
    record[name] = {"book": _digest(data), "cells": cells_digest(workspace / name)}


def prepare(workspace, out=print):
    """Make the workspace ready for JupyterLab (see the module's docstring); returns what it did, by name."""
    workspace = Path(workspace)
    workspace.mkdir(parents=True, exist_ok=True)
    record = _load_record(workspace)
    done = {}
    for name in chapters():
        status, stale = state(workspace, name, record)
        if status == "missing":
            copy_chapter(workspace, name, record)
            done[name] = "copied"
        elif status == "unedited" and stale:
            copy_chapter(workspace, name, record)
            done[name] = "updated"
        elif status == "edited" and stale:
            done[name] = "kept"
        elif status == "edited" and stale is None:
            done[name] = "foreign"
    _save_record(workspace, record)
    (workspace / "README.md").write_text(README)
    copied = [name for name, what in done.items() if what == "copied"]
    if copied:
        out(f"{_shown(workspace)}: {len(copied)} chapters copied from book/ (your working copy; git ignores it)")
    for name, what in done.items():
        if what == "updated":
            out(f"{_shown(workspace / name)}: updated to the book's newer version (you had not edited it)")
        elif what == "kept":
            out(f"{_shown(workspace / name)}: your edits kept; book/{name} has changed since "
                f"(make lab-refresh CHAPTERS={Path(name).stem} replaces it, after asking)")
        elif what == "foreign":
            out(f"{_shown(workspace / name)}: kept as it is (not a copy make lab made; "
                f"make lab-refresh CHAPTERS={Path(name).stem} replaces it, after asking)")
    return done


def refresh(workspace, names=(), assume_yes=False, ask=None, out=print):
    """Make the copies of ``names`` (every chapter if empty) afresh from ``book/``; an edited copy only when
    ``ask(question)`` is true (``--yes``; without a terminal the answer is no), kept in ``.replaced/``.
    Returns what it did, by name ("replaced", "kept" or "copied")."""
    workspace = Path(workspace)
    workspace.mkdir(parents=True, exist_ok=True)
    known = chapters()
    wanted = [name if name.endswith(".ipynb") else f"{name}.ipynb" for name in names] or list(known)
    unknown = [name for name in wanted if name not in known]
    if unknown:
        raise SystemExit(f"not a chapter of book/: {', '.join(unknown)}")
    if ask is None:
        ask = _ask_on_terminal
    record = _load_record(workspace)
    done = {}
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for name in wanted:
        status, _ = state(workspace, name, record)
        if status == "edited":
            question = f"{_shown(workspace / name)} has your edits: replace it with book/{name}?"
            if not (assume_yes or ask(question)):
                done[name] = "kept"
                out(f"{_shown(workspace / name)}: kept")
                continue
            kept = workspace / REPLACED / f"{Path(name).stem}-{stamp}.ipynb"
            kept.parent.mkdir(exist_ok=True)
            shutil.copy2(workspace / name, kept)
            out(f"{_shown(workspace / name)}: replaced; your version is {_shown(kept)}")
        done[name] = "copied" if status == "missing" else "replaced"
        copy_chapter(workspace, name, record)
    _save_record(workspace, record)
    fresh = [name for name, what in done.items() if what != "kept"]
    out(f"{_shown(workspace)}: {len(fresh)} of {len(wanted)} chapters made afresh from book/")
    return done


def _ask_on_terminal(question):
    if not sys.stdin.isatty():
        print(f"{question} [y/N] no (not a terminal; --yes replaces it)")
        return False
    return input(f"{question} [y/N] ").strip().lower() in ("y", "yes")


def _shown(path):
    path = Path(path).resolve()
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


def without_widget_state(model, path, contents_manager, **kwargs):
    """jupyter_server's pre-save hook: a notebook is saved without widget state and with a note in place of
    each widget view (see the module's docstring); every other output is saved as it is."""
    if model.get("type") != "notebook" or not isinstance(model.get("content"), dict):
        return
    notebook = model["content"]
    notebook.get("metadata", {}).pop("widgets", None)
    for cell in notebook.get("cells", []):
        for output in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            if WIDGET_VIEW in output.get("data", {}):
                output["data"] = {"text/plain": WIDGET_NOTE}
                output["metadata"] = {}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    prepare_command = commands.add_parser("prepare", help="copy the chapters that have no copy yet (make lab)")
    prepare_command.add_argument("workspace", type=Path)
    refresh_command = commands.add_parser("refresh", help="copies afresh from book/ (make lab-refresh)")
    refresh_command.add_argument("workspace", type=Path)
    refresh_command.add_argument("names", nargs="*", help="chapters (05_explorer or 05_explorer.ipynb); all if none")
    refresh_command.add_argument("--yes", action="store_true", help="replace edited copies without asking")
    arguments = parser.parse_args(argv)
    if arguments.command == "prepare":
        prepare(arguments.workspace)
    else:
        refresh(arguments.workspace, arguments.names, assume_yes=arguments.yes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
