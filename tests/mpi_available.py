"""Why the MPI tests would be skipped here (None: OpenMPI and mpi4py are installed)."""
from __future__ import annotations

import shutil


def mpi_missing() -> str | None:
    if shutil.which("mpirun") is None:
        return "OpenMPI not installed (`apt-get install openmpi-bin libopenmpi-dev`; `make test` does it)"
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return "mpi4py not installed (`pip install 'tsto-mdo[mpi]'`; `make test` does it)"
    return None
