"""The bench scripts write their own blocks of docs/performance.md and docs/verification.md
(bench/_doc.py): a script's run replaces what lies between its markers and nothing else."""
import os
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


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_bench_script_compiles(name):
    # the quick runs below run only some scripts; a script that does not parse fails here
    compile((ROOT / "bench" / f"{name}.py").read_text(), f"{name}.py", "exec")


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


def quick_cloverleaf(tmp_path, *args, env=None):
    """bench/cloverleaf.py --quick --repeat 1 on a copy of docs/performance.md: (the block,
    its rows by size); only the script's block may change."""
    doc = tmp_path / "performance.md"
    original = _doc.PERFORMANCE.read_text()
    doc.write_text(original)
    subprocess.run([sys.executable, str(ROOT / "bench" / "cloverleaf.py"), "--quick",
                    "--repeat", "1", "--doc", str(doc), *args], check=True,
                   capture_output=True, timeout=300, env=env)
    before, _, after = outside(original, "cloverleaf")
    b, block, a = outside(doc.read_text(), "cloverleaf")
    assert (b, a) == (before, after)
    assert "N = 120, 240" in block and "os.cpu_count()" in block
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[2:-1]]
            for r in block.splitlines() if r.startswith("| 120^2") or r.startswith("| 240^2")}
    assert set(rows) == {"120^2", "240^2"}
    assert all(float(r[2]) > 0 for r in rows.values())  # mmpc ns/cell/step, measured
    return block, rows


def test_cloverleaf_without_its_source_says_it_was_not_measured(tmp_path):
    """A fresh machine (no CloverLeaf checkout): the block still holds mmpc's
    times, and says in one line why CloverLeaf has none."""
    env = {k: v for k, v in os.environ.items() if k != "CLOVERLEAF_SRC"}
    block, rows = quick_cloverleaf(tmp_path, env=env)
    assert all(r[1] == "not measured" and r[3] == "" for r in rows.values())
    why = [line for line in block.splitlines() if line.startswith("CloverLeaf not measured")]
    assert why == ["CloverLeaf not measured: no CloverLeaf_Serial checkout given (--source or "
                   "CLOVERLEAF_SRC)."]
    block, rows = quick_cloverleaf(tmp_path, "--source", str(tmp_path), env=env)
    assert f"CloverLeaf not measured: no built clover_leaf executable in {tmp_path}." in block


@pytest.mark.skipif(not os.environ.get("CLOVERLEAF_SRC"),
                    reason="CLOVERLEAF_SRC names no CloverLeaf_Serial checkout here")
def test_cloverleaf_measured_beside_mmpc(tmp_path):
    block, rows = quick_cloverleaf(tmp_path)
    for cl, mm, ratio in ((float(r[1]), float(r[2]), float(r[3])) for r in rows.values()):
        assert cl > 0 and abs(ratio - mm / cl) < 0.01 + 0.005 * ratio
    assert "CloverLeaf 1.3" in block and "switches" in block


def test_cloverleaf_deck_and_wall_clock():
    import cloverleaf
    deck = ("*clover\n x_cells=960\n y_cells=960\n xmax=10.0\n end_step=87\n test_problem 2\n"
            "*endclover\n")
    assert cloverleaf.deck(deck, 240, 40) == deck.replace("960", "240").replace("87", "40")
    with pytest.raises(cloverleaf.NotMeasured):
        cloverleaf.deck(deck.replace(" end_step=87\n", ""), 240, 40)
    out = (" Wall clock   0.1\n Clover is finishing\n Wall clock   0.27006387710571289     \n"
           " First step overhead  -3.1E-004\n")
    assert cloverleaf.wall_clock(out) == 0.27006387710571289
    assert cloverleaf.wall_clock(out.replace("0.27006387710571289", "1.5E+01")) == 15.0
