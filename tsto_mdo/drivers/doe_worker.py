"""MPI entry of `tsto doe --procs N`: ``mpirun -n N python -m tsto_mdo.drivers.doe_worker OUT ATTEMPT``.

Every rank reads the sweep plan (``OUT/sweep.json``) and the pending case ids of this
attempt (``OUT/pending-ATTEMPT.json``, written by the launching process), takes its
round-robin share ``pending[rank::N]``, builds its own problems on ``MPI.COMM_SELF`` and
records to its own SQLite files (no PETSc needed: the ranks share nothing while they run).

The launching process reads all files together afterwards (:func:`tsto_mdo.drivers.doe_records.read_records`).

No rank outlives the launching ``tsto doe``: mpirun gets SIGTERM when the launcher dies
(:func:`die_with_parent`, Linux) and takes its ranks down with it, and every rank also
watches the launcher and its own parent (:func:`watch_parent`). Each rank registers in
``OUT/worker-ATTEMPT-rRANK.json`` so that the next sweep of the folder can stop any that
survived anyway (:func:`tsto_mdo.drivers.doe_parallel.stop_orphans`).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

# the process helpers, in their own module (the launcher uses them too); re-exported here
from .processes import die_with_parent, hostname, is_running, process_info, watch_parent  # noqa: F401
from ..outdir import atomic_write_text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m tsto_mdo.drivers.doe_worker OUT_DIR ATTEMPT", file=sys.stderr)
        return 2
    out, attempt = Path(argv[0]), argv[1]
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    job = json.loads((out / f"pending-{attempt}.json").read_text())
    watch_parent(job.get("parent"))
    me = out / f"worker-{attempt}-r{comm.rank}.json"
    atomic_write_text(me, json.dumps(process_info(os.getpid())))
    try:
        return _run(job, out, attempt, comm)
    finally:
        me.unlink(missing_ok=True)


def _run(job: dict, out: Path, attempt: str, comm) -> int:
    from mpi4py import MPI

    from ..case import load_case
    from .doe import run_cases
    from .doe_plan import PlannedCase

    config = load_case(job["source"] if job["source"] else job["raw_config"])
    # the launcher's plan (not re-generated here: OpenMDAO would set the throw-away
    # factor problem up on COMM_WORLD, which needs PETSc)
    pending = [PlannedCase(**c) for c in job["cases"]]
    records = out / "records"
    share = pending[comm.rank::comm.size]
    failures = {}
    run_cases(config, share, records, attempt, rank=comm.rank, size=comm.size, comm=MPI.COMM_SELF,
              on_setup_failure=lambda r: failures.__setitem__(r.planned.case_id, r.error))
    if failures:
        atomic_write_text(out / f"setup-failures-{attempt}-r{comm.rank}.json", json.dumps(failures))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # Ctrl-C forwarded by mpirun: finished cases are on disk
        sys.exit(130)
