"""Small runs for the bounds-checked build (.ci/debug): every kernel family at least once --
the single- and multi-material remap (orders 1-3), MPM and PIC sweeps with merging, the band
and history variables, r-z, the moving mesh -- each with --check's invariants after every step."""
import os
import time

import mmpc

# the scratch copy .ci/debug built (it runs this from there), not the checkout's release build
assert os.path.realpath(mmpc.__file__).startswith(os.path.realpath(os.getcwd()) + os.sep), \
    mmpc.__file__
RUNS = [
    ("cross", "mpm", None, dict(nx=16, ny=16, t_end=1.0, cfl=0.1)),
    ("cross", "pic", None, dict(nx=16, ny=16, t_end=1.0)),
    ("cross", "grid", None, dict(nx=16, ny=16, t_end=1.0, remap_order=1)),
    ("blast", "mpm", None, dict(nx=24, ny=24, t_end=5.0, history="peak_pressure")),
    ("blast", "grid", None, dict(nx=24, ny=24, t_end=5.0, remap_order=3)),
    ("shell", "mpm", "band", dict(nx=16, ny=16, t_end=0.02, history="peak_pressure:max")),
    ("sod2", None, None, dict(nx=50, t_end=0.1, remap_order=3)),
    ("noh", None, None, dict(nx=20, t_end=0.1)),
    ("sod2", None, None, dict(nx=50, t_end=0.1, remap=False)),
]
print("bounds-checked kernels from", mmpc.__file__)
for name, method, coverage, params in RUNS:
    t0 = time.perf_counter()
    r = mmpc.run_case(name, method=method, particles=coverage, check=True, **params)
    print(f"  {name} {method or ''} {coverage or ''} {params}: {r.summary['steps']} steps, "
          f"{time.perf_counter() - t0:.1f} s", flush=True)
