"""Nothing is lost on a crash: a run killed at any moment, even in the middle of
writing, leaves its last complete snapshot and checkpoint readable, and `--restart` continues
from them to the same result, bit for bit, as a run never stopped."""
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MMPC = [sys.executable, "-m", "mmpc.cli"]
# many snapshots (each with a checkpoint), the run long enough to be killed in the middle: 221
# steps at 36^2 (4.4 s of stepping on a loaded 2-core machine, 7.2 s at 48^2), so after the 3
# or 4 snapshots of 30 the tests wait for, nearly 90 % of the run is left to be killed in,
# far more than the 20 ms they poll at (the property does not depend on the grid)
N = 36
ARGS = ["run", "blast", "--set", f"nx={N}", "--set", f"ny={N}", "--set", "size=4",
        "--set", "t_end=30", "--set", "outputs=30", "--quiet"]
WAIT = 60.0  # seconds: generous on a loaded 2-core machine


def snapshots(d):
    from mmpc.io import read_series
    return read_series(d) if (d / "run.pvd").exists() else []


def wait_for(pred, proc, what):
    t0 = time.time()
    while not pred():
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {what} (status {proc.returncode})")
        if time.time() - t0 > WAIT:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.02)


def last_density(d):
    from mmpc.io import read_grid
    t, f = snapshots(d)[-1]
    return t, read_grid(f)["density"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref") / "run"
    subprocess.run(MMPC + ARGS + ["--out", str(d)], check=True, cwd=ROOT)
    return d


def check_readable_and_restart(d, reference):
    from mmpc.io import load_checkpoint, read_grid
    series = snapshots(d)
    assert len(series) >= 2
    for _, f in series:  # every snapshot the series lists is whole
        assert read_grid(f)["density"].size == N * N
    arrays, meta = load_checkpoint(d / "checkpoint.npz")
    assert meta["n_out"] <= len(series) - 1
    p = subprocess.run(MMPC + ["run", "--restart", str(d), "--quiet"], cwd=ROOT,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert not [f for f in d.iterdir() if ".tmp" in f.name]  # the restart cleared them
    t, rho = last_density(d)
    t_ref, rho_ref = last_density(reference)
    assert t == t_ref and np.array_equal(rho, rho_ref)
    assert len(snapshots(d)) == len(snapshots(reference))


def test_sigkill_mid_run_then_restart(tmp_path, reference):
    d = tmp_path / "run"
    proc = subprocess.Popen(MMPC + ARGS + ["--out", str(d)], cwd=ROOT)
    wait_for(lambda: len(snapshots(d)) >= 4, proc, "four snapshots")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    check_readable_and_restart(d, reference)


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_after_the_step_with_a_checkpoint(tmp_path, reference, sig, status):
    import json
    d = tmp_path / "run"
    proc = subprocess.Popen(MMPC + ARGS + ["--out", str(d)], cwd=ROOT)
    wait_for(lambda: len(snapshots(d)) >= 3, proc, "three snapshots")
    proc.send_signal(sig)
    assert proc.wait(timeout=WAIT) == status
    s = json.loads((d / "summary.json").read_text())
    assert s["complete"] is False and s["stopped_by"] == signal.Signals(sig).name
    check_readable_and_restart(d, reference)


def test_killed_in_the_middle_of_writing_the_checkpoint(tmp_path, reference):
    # the second checkpoint write is made to stop half way (bytes on disk, then a pause);
    # the run is killed there: the first checkpoint must still be whole
    d = tmp_path / "run"
    marker = tmp_path / "writing"
    code = textwrap.dedent(f"""
        import sys, time, numpy as np
        import mmpc.io.checkpoint as ck
        real = np.savez
        calls = []
        def slow_savez(f, **kw):
            calls.append(1)
            if len(calls) < 2:
                return real(f, **kw)
            f.write(b"PK\\x03\\x04 half a checkpoint")
            f.flush()
            open({str(marker)!r}, "w").close()
            time.sleep(60)
        ck.np.savez = slow_savez
        from mmpc.cli import main
        sys.exit(main({(ARGS + ['--out', str(d)])!r}))
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    wait_for(marker.exists, proc, "the second checkpoint write")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    leftovers = [p.name for p in d.iterdir() if ".tmp" in p.name]
    assert leftovers  # the half-written file is the temporary one, beside the target
    check_readable_and_restart(d, reference)
