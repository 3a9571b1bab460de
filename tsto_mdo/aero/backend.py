"""The vortex-lattice back end by name (thesis section 2.4.1, Fig. 2.9: "VSPAERO" column).

The interface (:class:`~tsto_mdo.aero.polar.VLMPolar`) is in :mod:`tsto_mdo.aero.polar`.
The vortex-lattice lift is linear in alpha, so a few solves per Mach give the whole
polar; no back end runs one solve per table cell. Back ends: ``"avl"`` (optvl, the
default, :mod:`tsto_mdo.aero.avl`) and ``"vspaero"`` (OpenVSP, :mod:`tsto_mdo.aero.vspaero`).
"""
from __future__ import annotations

from contextlib import contextmanager

from .polar import VortexLatticeBackend

_INSTANCES: dict[tuple, VortexLatticeBackend] = {}
_SOLVER_LOG_DIR: str | None = None  # run-time, not design: set by solver_log() only

# back ends that keep solver files (input, output, log) on request; AVL runs in-process
# through optvl and has none
KEEPS_SOLVER_LOG = ("vspaero",)


@contextmanager
def solver_log(directory):
    """Within the block, back ends built by :func:`get_backend` that run an external solver
    (VSPAERO) keep each call's input, output and log in a folder under ``directory``
    (``None``: nothing kept, the default). Results do not depend on it. The CLI's
    ``--solver-log`` flag: ``OUT/vspaero_log/``. A polar already cached in the process is
    not solved again, so it leaves no log."""
    global _SOLVER_LOG_DIR
    previous = _SOLVER_LOG_DIR
    _SOLVER_LOG_DIR = None if directory is None else str(directory)
    try:
        yield
    finally:
        _SOLVER_LOG_DIR = previous


def backend_unavailable(name: str) -> str | None:
    """Why the back end ``name`` cannot run here (with what to install), or None."""
    if name == "vspaero":
        from .vspaero import VSPAeroUnavailable, check_install
        try:
            check_install()
        except VSPAeroUnavailable as exc:
            return str(exc)
    return None


def get_backend(name: str, **options) -> VortexLatticeBackend:
    """The back end called ``name`` ("avl" or "vspaero"); options go to its constructor.

    One instance per (name, options) for the process, so that a back end's own caches
    (solvers, polars per geometry and Mach) live across table builds. A back end that keeps
    solver files gets the directory of an enclosing :func:`solver_log` as ``log_dir``
    (unless the options name one).
    """
    if name in KEEPS_SOLVER_LOG and "log_dir" not in options:
        options["log_dir"] = _SOLVER_LOG_DIR
    key = (name, tuple(sorted(options.items())))
    if key in _INSTANCES:
        return _INSTANCES[key]
    if name == "avl":
        from .avl import AVLBackend
        backend = AVLBackend(**options)
    elif name == "vspaero":
        from .vspaero import VSPAeroBackend
        backend = VSPAeroBackend(**options)
    else:
        raise ValueError(f"aero back end {name!r} is unknown; allowed values are 'avl', 'vspaero'")
    _INSTANCES[key] = backend
    return backend
