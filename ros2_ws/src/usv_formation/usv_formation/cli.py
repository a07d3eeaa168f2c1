"""What the command-line tools share: paths as the user typed them, checked up front."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def caller_path(path: str | Path) -> Path:
    """`path` as the user meant it: a relative one is relative to the folder they ran the
    script from (USV_CALLER_DIR, set by the scripts that change to the repository root
    before they start us), else to the current folder."""
    p = Path(path).expanduser()
    return p if p.is_absolute() else Path(os.environ.get("USV_CALLER_DIR", ".")) / p


def out_folder(path: str | Path, option: str = "--out") -> Path | None:
    """`path` as a folder, made with its parents if need be; None after one line on stderr
    naming `option` and the reason, for the tool to exit 2 (no traceback for a bad path)."""
    p = caller_path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"error: {option} {p}: cannot create folder ({exc.strerror or exc})", file=sys.stderr)
        return None
    return p


def writable_file(path: str | Path, option: str = "--json") -> Path | None:
    """`path`, checked before a long run that ends by writing it (so that its results are
    not lost then): its folder exists and may be written, and it is not a folder itself.
    None after one line on stderr naming `option`, for the tool to exit 2."""
    p = caller_path(path)
    why = ("is a folder" if p.is_dir() else
           "its folder does not exist" if not p.parent.is_dir() else
           "its folder may not be written" if not os.access(p.parent, os.W_OK) else
           "may not be written" if p.exists() and not os.access(p, os.W_OK) else "")
    if why:
        print(f"error: {option} {p}: {why}", file=sys.stderr)
        return None
    return p


def table_tool(prog: str, doc: str, default_out: str, add_options=None, argv=None):
    """The options every table-making tool takes (--out, --scenarios, and its own from
    `add_options(parser)`), parsed: (args, the output folder), the folder None after the
    error line (exit 2)."""
    import argparse
    ap = argparse.ArgumentParser(prog=prog, description=doc.split("\n")[0])
    if add_options is not None:
        add_options(ap)
    ap.add_argument("--out", default=None, help=f"output folder (default: {default_out})")
    ap.add_argument("--scenarios", default="scenarios")
    args = ap.parse_args(argv)
    return args, out_folder(args.out or Path(default_out).resolve())
