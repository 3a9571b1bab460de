"""Which failures of a DOE point are the machine's, not the design's.

A point that fails because this process lacks something -- a package (ImportError), a file
or a disk (OSError), memory (MemoryError) -- or whose optimizer is not installed where the
point ran says nothing about the design: it is recorded with ``environment`` set and run
again by the next sweep of the folder, instead of counting as done. An analysis failure of
the design (an ``om.AnalysisError``, a bad value) is a result and stays recorded.

A sweep record keeps only the traceback text (OpenMDAO's SqliteRecorder stores the
message, not the exception): its last exception line names the type, which
:func:`environment_failure_in` maps back to the built-in class -- the type, never the
wording of the message. Imports nothing of the package (the record writers and readers
both use it).
"""
from __future__ import annotations

import builtins
import re

ENVIRONMENT_ERRORS = (ImportError, OSError, MemoryError)
# the prefix of an environment failure's recorded message (readers show it as it is)
PREFIX = "environment (retried on the next run): "

# the exception line of a traceback: a (dotted) type name, then ":" and the message or nothing
_EXCEPTION_LINE = re.compile(r"^([A-Za-z_][\w.]*(?:Error|Exception|Interrupt|Exit))(?::|$)")


def is_environment_error(exc: BaseException) -> bool:
    return isinstance(exc, ENVIRONMENT_ERRORS)


def unmasked(exc: BaseException) -> BaseException:
    """The environment error OpenMDAO masked, else ``exc``. OpenMDAO 3.45's
    ``System._call_user_function`` prefixes the component's name to ``args[0]`` of an error
    out of ``compute``; for an ``OSError(errno, text)`` (what ``open`` or ``subprocess`` raise)
    ``args[0]`` is the errno and the prefixing itself fails with a TypeError, raised while
    handling the OSError. That TypeError is this mechanism exactly when its context is an
    environment error whose ``args[0]`` is not a string."""
    ctx = exc.__context__
    if (isinstance(exc, TypeError) and ctx is not None and is_environment_error(ctx)
            and ctx.args and not isinstance(ctx.args[0], str)):
        return ctx
    return exc


def environment_failure_in(traceback_text: str) -> bool:
    """Whether a recorded traceback ends in an environment error (a built-in type that is
    one of :data:`ENVIRONMENT_ERRORS` or a subclass: ModuleNotFoundError, FileNotFoundError...)."""
    lines = [ln.strip() for ln in (traceback_text or "").strip().splitlines() if ln.strip()]
    for ln in reversed(lines):  # the last exception line decides (a chained cause does not)
        m = _EXCEPTION_LINE.match(ln)
        if m:
            name = m.group(1)
            cls = getattr(builtins, name, None) if "." not in name else None
            return isinstance(cls, type) and issubclass(cls, ENVIRONMENT_ERRORS)
    return False
