"""What the bench scripts share: the options every one takes (`--quick`, `--doc`), the machine
line of a block, and writing a script's block into a document of docs/.

A block is the Markdown between `<!-- bench/NAME.py: begin -->` and `<!-- bench/NAME.py: end -->`;
a script replaces its own block and keeps every other line of the file as it is (a document
without the block gets it appended at the end).
"""
from __future__ import annotations

import argparse
import datetime
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DOCS = ROOT / "docs"
PERFORMANCE = DOCS / "performance.md"
VERIFICATION = DOCS / "verification.md"


def markers(script_name: str):
    return (f"<!-- bench/{script_name}.py: begin -->", f"<!-- bench/{script_name}.py: end -->")


def write_block(doc_path, script_name: str, markdown: str) -> Path:
    """Put `markdown` between the markers of bench/`script_name`.py in `doc_path` (written
    atomically); the text outside the markers is kept byte for byte."""
    from mmpc.io import atomic_path
    doc_path = Path(doc_path)
    begin, end = markers(script_name)
    text = doc_path.read_text() if doc_path.exists() else ""
    block = f"{begin}\n{markdown.strip()}\n{end}"
    i, j = text.find(begin), text.find(end)
    if i < 0 and j < 0:
        new = text + ("\n" if text and not text.endswith("\n") else "") + \
            ("\n" if text else "") + block + "\n"
    elif i < 0 or j < i or text.count(begin) > 1 or text.count(end) > 1:
        raise ValueError(f"{doc_path}: the markers of bench/{script_name}.py are not one "
                         f"begin followed by one end")
    else:
        new = text[:i] + block + text[j + len(end):]
    with atomic_path(doc_path) as tmp:
        Path(tmp).write_text(new)
    return doc_path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def machine_line(sizes: str) -> str:
    """One line: the date, the machine, its load when the block is written (the cores are
    shared: a load above os.cpu_count() slows every timing) and the sizes the numbers are
    from."""
    today = datetime.date.today().isoformat()
    return (f"*Measured {today} on {cpu_model()}, os.cpu_count() = {os.cpu_count()}, load "
            f"average {os.getloadavg()[0]:.1f}; {sizes}.*")


def parser(doc: str, default_doc: Path) -> argparse.ArgumentParser:
    """A script's options: its docstring's first line as the description, --quick (small
    sizes, for the test) and --doc (the document the block goes to; `--doc -` writes none).
    A quick run writes no document unless --doc names one: its numbers are not the ones the
    committed tables are from."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    default_doc = Path(default_doc)
    shown = default_doc.relative_to(ROOT) if default_doc.is_relative_to(ROOT) else default_doc
    ap.add_argument("--quick", action="store_true",
                    help="small sizes (seconds); writes no document unless --doc is given")
    ap.add_argument("--doc", default=None,
                    help=f"document to write the block into (default "
                         f"{shown}, none with --quick; '-' for none)")
    ap.set_defaults(default_doc=str(default_doc))
    return ap


def target(args) -> str:
    """The document a script's block goes to: --doc, else none for a quick run, else the
    script's own document ('-': none)."""
    if args.doc is not None:
        return args.doc
    return "-" if args.quick else args.default_doc


class Table:
    """A Markdown table, printed line by line as it is measured (the header first, then each
    row); notes are lines after it."""

    def __init__(self, *columns):
        self.lines = []
        self._add("| " + " | ".join(columns) + " |", "|" + "---|" * len(columns))

    def _add(self, *lines):
        self.lines += lines
        print("\n".join(lines), flush=True)

    def row(self, *cells):
        self._add("| " + " | ".join(str(c) for c in cells) + " |")

    def note(self, *text):
        self._add("", *text)


def publish(args, script_name: str, sizes: str, table: Table) -> None:
    """Write the block (the machine line, then the table, which is printed already) into
    the document target() names, and print the machine line."""
    line = machine_line(sizes)
    md = "\n".join([line, ""] + table.lines)
    print(line, flush=True)
    doc = target(args)
    if doc != "-":
        write_block(doc, script_name, md)
        print(f"wrote the bench/{script_name}.py block of {doc}")
