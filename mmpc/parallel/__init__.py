"""Runs over several processes (MPI through mpi4py, the `mpi` extra): the Cartesian
decomposition of the grid (decomposition), the processes and rank 0's folder checks
(communicator), the halo exchange (exchange) and one rank's part of the run with the
collective operations the run needs (domain). One process is the 1 x 1 decomposition of the
same code."""
from .communicator import (each, is_root, launched, quiet_others, root_begin, root_decides,
                           root_failed, root_ready,  # noqa: F401
                           wait_for_root, world)
from .decomposition import Blocks, choose, layout, split  # noqa: F401
from .domain import Domain, WholeRun, assemble  # noqa: F401
