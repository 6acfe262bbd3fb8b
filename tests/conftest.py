import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

# The shared helpers live in tests/helpers.py; ROOT and run_case stay importable from here for
# the modules that take them from conftest.
from helpers import ROOT, run_case, shared_run  # noqa: E402,F401
