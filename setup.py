"""Build the Cython kernels. All compiler directives live here, in one place.

MMPC_DEBUG=1 builds with bounds checks on and wrap-around off, so that a negative index is caught
too (.ci/debug runs small cases on such a build).
"""
import os

import numpy
from Cython.Build import cythonize
from setuptools import Extension, setup

DEBUG = os.environ.get("MMPC_DEBUG", "0") == "1"
if os.environ.get("MMPC_STRICT", "0") == "1":  # ./run (and so CI): a Cython warning fails the build
    import Cython.Compiler.Options
    Cython.Compiler.Options.warning_errors = True
directives = dict(
    language_level=3,
    boundscheck=DEBUG,
    wraparound=False,
    cdivision=True,
    initializedcheck=DEBUG,
    nonecheck=False,
    # what the compiler reports: unused variables and arguments, a variable read before set
    **{"warn.unused": True, "warn.unused_arg": True, "warn.maybe_uninitialized": True},
)
KERNELS = ["lagrange", "remap", "halo", "multi", "particles", "psweep", "plagrange", "pmerge",
           "lagmesh"]
extensions = [
    Extension(
        f"mmpc._{name}",
        [f"mmpc/_{name}.pyx"],
        include_dirs=[numpy.get_include()],
        extra_compile_args=(["-O3"] if not DEBUG else ["-O0", "-g"]) + ["-fopenmp"],
        extra_link_args=["-fopenmp"],
        define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")],
    )
    for name in KERNELS
]
# both steps on every core: Cython's translation and the C compiler's (a fresh build is a
# third of CI's time on two cores)
JOBS = os.cpu_count() or 1
setup(ext_modules=cythonize(extensions, compiler_directives=directives, nthreads=JOBS),
      options={"build_ext": {"parallel": JOBS}})
