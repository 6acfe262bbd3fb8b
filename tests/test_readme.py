"""The README's command block, run as a newcomer runs it: every `.venv/bin/mmpc` line in order,
in one empty folder, each must succeed (so a line that an earlier line's folder refuses, or a
flag that no longer exists, fails here and not in a user's shell).

One override keeps it fast, the one the README names under the block: every new `mmpc run`
gets `--set nx=16 --set ny=16` appended (a later --set wins; every case takes nx and ny), and
`figures` gets `--quick`. The fast variant leaves out `figures` and `study` (their quick runs
are tests/test_render.py's and tests/test_study.py's, 20 s and minutes); the slow one runs
every line. The `./run` lines are the set-up and the bench (tests/test_bench.py)."""
import re
import shlex

import pytest

from helpers import ROOT, cli

SMALL = ["--set", "nx=16", "--set", "ny=16"]


def readme_commands():
    """The `.venv/bin/mmpc` lines of the README's sh blocks, as argv lists, in order."""
    text = (ROOT / "README.md").read_text()
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            argv = shlex.split(line, comments=True)
            if argv and argv[0] == ".venv/bin/mmpc":
                lines.append(argv[1:])
    return lines


def small(argv):
    """The README's override: new runs at 16 x 16 cells, figures at --quick."""
    if argv[0] == "run" and "--restart" not in argv:
        return argv + SMALL
    if argv[0] == "figures" and "--quick" not in argv:
        return argv + ["--quick"]
    return argv


def run_in_order(folder, monkeypatch, skip=()):
    monkeypatch.chdir(folder)
    ran = []
    for argv in readme_commands():
        if argv[0] in skip:
            continue
        code, out, err = cli(*small(argv))
        assert code == 0, (" ".join(argv), code, err)
        ran.append(argv)
    return ran


def _check_products(folder):
    # what the lines promise to leave, looked at once they all ran
    assert (folder / "blast.png").stat().st_size > 0
    # `export runs/cross` wrote runs/cross/export, and `run cross --overwrite` cleared it again
    assert not (folder / "runs" / "cross" / "export").exists()
    assert (folder / "runs" / "blast_history" / "peak_pressure.png").is_file()
    for d in ("sod", "blast", "cross_pic", "shock1d", "blast_band", "cross", "sod2"):
        assert (folder / "runs" / d / "summary.json").is_file(), d


def test_the_readme_commands_run_in_order(tmp_path, monkeypatch):
    ran = run_in_order(tmp_path, monkeypatch, skip=("figures", "study"))
    assert len(ran) >= 14  # the block was found and parsed (it has 18 mmpc lines)
    _check_products(tmp_path)


@pytest.mark.slow
def test_the_readme_commands_run_in_order_all_of_them(tmp_path, monkeypatch):
    ran = run_in_order(tmp_path, monkeypatch)
    assert {"figures", "study"} <= {a[0] for a in ran}
    _check_products(tmp_path)
    assert (tmp_path / "docs" / "figures" / "index.md").is_file()


def test_the_files_table_names_every_file_a_run_folder_holds(tmp_path):
    """Each file a particle run leaves in its folder (hidden ones too) has its row in the
    README's Files table (digits read as NNNN)."""
    text = (ROOT / "README.md").read_text()
    table = text[text.index("## Files"):text.index("Units are the scene's own")]
    out = tmp_path / "r"
    code, _, err = cli("run", "cross", "--out", str(out), "--quiet", *SMALL, "--set",
                       "outputs=1")
    assert code == 0, err
    names = {re.sub(r"\d{4}", "NNNN", p.name) for p in out.iterdir()}
    assert {"run.pvd", "checkpoint.npz", ".mmpc.lock"} <= names
    for name in names:
        assert f"`{name}`" in table, name


def test_every_case_describes_itself_in_a_whole_sentence():
    # `mmpc cases` prints the description: the docstring's first paragraph, ending a sentence
    code, out, _ = cli("cases")
    assert code == 0
    for line in out.splitlines():
        assert line.rstrip().endswith("."), line


def test_cases_params_lists_the_keys_every_case_takes():
    from mmpc.params import GENERIC
    code, out, _ = cli("cases", "--params", "sod")
    assert code == 0 and "every case also takes:" in out
    listed = {line.split("=")[0].strip() for line in out.splitlines() if "=" in line}
    assert set(GENERIC) <= listed and {"remap", "history", "burn_k"} <= listed


def test_the_run_script_cites_only_files_of_the_repository():
    text = (ROOT / "run").read_text()
    for name in set(re.findall(r"[\w./-]+\.md\b", text)):
        assert (ROOT / name).is_file() or list(ROOT.glob(f"**/{name}")), name
