"""Analysis errors that name the failing discipline.

Each discipline of the mission model has its own subclass of ``om.AnalysisError`` whose
``discipline`` attribute says which one failed, so that a caller (the DOE deciding which
recorded outputs are stale, a driver, a report) reads the failing discipline from the
error's type instead of searching its message for component names.

The Mission group wraps each discipline with :func:`raise_as_discipline`: a plain
``AnalysisError`` raised inside it (by the physics functions or a component) leaves it as
that discipline's error, with the same message and the original as its cause.

A recorded case keeps only the traceback text (OpenMDAO's SqliteRecorder stores the
message, not the exception). Its last exception line starts with the error's fully
qualified type name, which :func:`discipline_from_traceback` maps back to the class --
the type, never the wording of the message.
"""
from __future__ import annotations

import re

import openmdao.api as om


class DisciplineAnalysisError(om.AnalysisError):
    """An analysis that cannot complete, raised by the discipline named in ``discipline``."""

    discipline: str = ""  # a class attribute: the type alone identifies the discipline


class VehicleAnalysisError(DisciplineAnalysisError):
    """Propulsion, geometry, planform or the mass loop (the Vehicle group)."""

    discipline = "vehicle"


class AeroAnalysisError(DisciplineAnalysisError):
    """The aerodynamic tables (Aerodynamics component)."""

    discipline = "aero"


class FirstStageAnalysisError(DisciplineAnalysisError):
    """The first-stage trajectory: ascent, turn, re-entry, glide, landing."""

    discipline = "first_stage_trajectory"


class UpperStageAnalysisError(DisciplineAnalysisError):
    """The upper-stage trajectory: burns and coast to the target orbit."""

    discipline = "upper_stage_trajectory"


DISCIPLINE_ERRORS: dict[str, type[DisciplineAnalysisError]] = {
    cls.discipline: cls for cls in (VehicleAnalysisError, AeroAnalysisError, FirstStageAnalysisError,
                                    UpperStageAnalysisError)}
_BY_TYPE_NAME = {f"{cls.__module__}.{cls.__qualname__}": cls for cls in DISCIPLINE_ERRORS.values()}


def raise_as_discipline(system, discipline: str) -> None:
    """Make every AnalysisError out of ``system`` (a component's ``compute`` or a group's
    nonlinear solve) a :class:`DisciplineAnalysisError` of ``discipline``.

    An error that already names a discipline (raised by an inner one) passes unchanged.
    """
    cls = DISCIPLINE_ERRORS[discipline]
    attr = "_solve_nonlinear" if isinstance(system, om.Group) else "compute"
    original = getattr(system, attr)

    def wrapped(*args, **kwargs):
        try:
            return original(*args, **kwargs)
        except DisciplineAnalysisError:
            raise
        except om.AnalysisError as exc:
            raise cls(str(exc)) from exc

    setattr(system, attr, wrapped)


_EXC_LINE = re.compile(r"^([A-Za-z_][\w.]*)(?::|$)")


def discipline_from_traceback(text: str) -> str | None:
    """The discipline of the error a formatted traceback ends with (None: not a discipline's).

    The exception line of the last traceback block (the error finally raised, after any
    chained cause) starts with the type's qualified name; only the registered discipline
    error types are recognised.
    """
    lines = (text or "").splitlines()
    starts = [i for i, ln in enumerate(lines) if ln.startswith("Traceback (most recent call last)")]
    for ln in lines[starts[-1] + 1 if starts else 0:]:
        if not ln or ln[0].isspace():
            continue  # the frames of the traceback are indented
        m = _EXC_LINE.match(ln)
        cls = _BY_TYPE_NAME.get(m.group(1)) if m else None
        return cls.discipline if cls is not None else None
    return None
