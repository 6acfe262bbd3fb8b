"""The bench scripts write their own blocks of docs/performance.md and docs/verification.md
(bench/_doc.py): a script's run replaces what lies between its markers and nothing else."""
import subprocess
import sys

import pytest

from helpers import ROOT

sys.path.insert(0, str(ROOT / "bench"))
import _doc  # noqa: E402

SCRIPTS = sorted(p.stem for p in (ROOT / "bench").glob("*.py") if not p.stem.startswith("_"))


def outside(text, name):
    begin, end = _doc.markers(name)
    i, j = text.index(begin), text.index(end)
    return text[:i], text[i + len(begin):j], text[j + len(end):]


def test_a_quick_run_writes_its_block_and_keeps_the_rest_of_the_doc(tmp_path):
    doc = tmp_path / "performance.md"
    original = _doc.PERFORMANCE.read_text()
    doc.write_text(original)
    subprocess.run([sys.executable, str(ROOT / "bench" / "grind.py"), "--quick", "--doc",
                    str(doc)], check=True, capture_output=True, timeout=120)
    before, old_block, after = outside(original, "grind")
    new = doc.read_text()
    b, block, a = outside(new, "grind")
    assert (b, a) == (before, after)
    assert block != old_block
    assert "N = 40, 80" in block and "os.cpu_count()" in block
    rows = [r for r in block.splitlines() if r.startswith("| 40^2") or r.startswith("| 80^2")]
    assert len(rows) == 2
    ns = [float(r.split("|")[3]) for r in rows]  # mmpc ns/cell/step: measured, positive
    assert all(v > 0 for v in ns)


def test_a_quick_run_writes_no_document_unless_asked(tmp_path, capsys):
    """`./run bench grind --quick` must not put quick numbers into the committed tables: a
    quick run writes its script's default document only when --doc names it."""
    doc = tmp_path / "performance.md"
    doc.write_text("# Performance\n")
    table = _doc.Table("a")
    table.row(1)
    for argv, written in ((["--quick"], False), (["--quick", "--doc", str(doc)], True),
                          ([], True), (["--doc", "-"], False)):
        doc.write_text("# Performance\n")
        _doc.publish(_doc.parser("x.\n", doc).parse_args(argv), "x", "sizes", table)
        assert ("bench/x.py: begin" in doc.read_text()) == written, argv


def test_a_doc_without_the_block_gets_it_appended_and_a_broken_one_is_refused(tmp_path):
    doc = tmp_path / "d.md"
    doc.write_text("# Title\n\nprose\n")
    _doc.write_block(doc, "x", "| a |")
    assert doc.read_text() == ("# Title\n\nprose\n\n<!-- bench/x.py: begin -->\n| a |\n"
                               "<!-- bench/x.py: end -->\n")
    _doc.write_block(doc, "x", "| b |")  # again: replaced in place
    assert doc.read_text().count("begin -->") == 1 and "| b |" in doc.read_text()
    doc.write_text("<!-- bench/x.py: end -->\n<!-- bench/x.py: begin -->\n")
    with pytest.raises(ValueError):
        _doc.write_block(doc, "x", "| c |")


def test_every_bench_script_has_its_block_in_the_docs():
    docs = _doc.PERFORMANCE.read_text() + _doc.VERIFICATION.read_text()
    for name in SCRIPTS:
        begin, end = _doc.markers(name)
        assert docs.count(begin) == 1 and docs.count(end) == 1, name
