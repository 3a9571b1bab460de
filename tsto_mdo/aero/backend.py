"""The vortex-lattice back end by name (thesis section 2.4.1, Fig. 2.9: "VSPAERO" column).

The interface (:class:`~tsto_mdo.aero.polar.VLMPolar`) is in :mod:`tsto_mdo.aero.polar`.
The vortex-lattice lift is linear in alpha, so a few solves per Mach give the whole
polar; no back end runs one solve per table cell. Back ends: ``"avl"`` (optvl, the
default, :mod:`tsto_mdo.aero.avl`) and ``"vspaero"`` (OpenVSP, :mod:`tsto_mdo.aero.vspaero`).
"""
from __future__ import annotations

from .polar import VortexLatticeBackend

_INSTANCES: dict[tuple, VortexLatticeBackend] = {}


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
    (solvers, polars per geometry and Mach) live across table builds.
    """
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
