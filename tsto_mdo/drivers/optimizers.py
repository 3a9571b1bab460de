"""Which optimizers `tsto optimize` can drive: library, algorithm, option names, availability.

One row per (library, algorithm) says under which of the optimizer's own option names the
case's ``max_iterations`` and ``tolerance`` go, which option is its constraint (feasibility)
tolerance, where it writes its output file and how that file states the iteration count.
:func:`resolve_optimizer` turns a case's ``[optimize]`` table into a checked
:class:`OptimizerChoice` before anything is set up: an optimizer that is not installed, an
unknown algorithm or an option the optimizer does not accept is a CaseError (exit 2) that
says what to install or what is allowed.

The options (name and type) are checked before any model is set up, by the optimizer itself
where it can say: pyOptSparse's ``setOption`` against the types each of its optimizers lists,
IPOPT's option registry through a one-variable cyipopt problem (name, type and range, also
for the IPOPT options pyOptSparse passes through unchecked); SciPy's against the names and
types the Options section of each method's documentation gives
(``scipy.optimize.show_options``).
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..case import CaseError

INSTALL = {
    "ipopt": "pip install 'tsto-mdo[opt]' (PyPI cyipopt-wheels: cyipopt with IPOPT 3.14 and MUMPS bundled)",
    "pyoptsparse": "pyOptSparse has no PyPI wheel: build it from https://github.com/mdolab/pyoptsparse "
                   "(or conda install -c conda-forge pyoptsparse)",
}


@dataclass(frozen=True)
class Algorithm:
    library: str  # "scipy" | "ipopt" | "pyoptsparse"
    name: str
    max_iterations: str  # the optimizer's option for optimize.max_iterations
    tolerance: str  # ... for optimize.tolerance (optimality)
    feasibility: str | None = None  # its constraint tolerance, also set to optimize.tolerance
    output_file: tuple[str, str] | None = None  # (option, file name) written under --out
    iterations: str | None = None  # regex of the iteration count in the output file (last match)
    gradient: bool = True
    note: str = ""


ALGORITHMS = {a.library + ":" + a.name: a for a in (
    # SciPy SLSQP's `acc` (tol) bounds the objective change and the constraint violation
    Algorithm("scipy", "SLSQP", "maxiter", "tol", feasibility="tol"),
    Algorithm("scipy", "COBYLA", "maxiter", "tol", feasibility="catol", gradient=False),
    Algorithm("ipopt", "IPOPT", "max_iter", "tol", feasibility="constr_viol_tol",
              output_file=("output_file", "IPOPT.out"), iterations=r"Number of Iterations\.+:\s*(\d+)"),
    Algorithm("pyoptsparse", "SLSQP", "MAXIT", "ACC", feasibility="ACC",
              output_file=("IFILE", "SLSQP.out"), iterations=r"ITER =\s*(\d+)"),
    Algorithm("pyoptsparse", "IPOPT", "max_iter", "tol", feasibility="constr_viol_tol",
              output_file=("output_file", "IPOPT.out"), iterations=r"Number of Iterations\.+:\s*(\d+)"),
    Algorithm("pyoptsparse", "CONMIN", "ITMAX", "DELFUN", output_file=("IFILE", "CONMIN.out"),
              iterations=r"NUMBER OF ITERATIONS =\s*(\d+)"),
    Algorithm("pyoptsparse", "PSQP", "MIT", "TOLG", output_file=("IFILE", "PSQP.out"),
              iterations=r"NIT=\s*(\d+)"),
    Algorithm("pyoptsparse", "SNOPT", "Major iterations limit", "Major optimality tolerance",
              feasibility="Major feasibility tolerance", output_file=("Print file", "SNOPT_print.out"),
              iterations=r"No\. of major iterations\s+(\d+)",
              note="SNOPT is licensed: it must be compiled into pyOptSparse from its own source"),
)}
DEFAULT_ALGORITHM = {"scipy": "SLSQP", "ipopt": "IPOPT", "pyoptsparse": "SLSQP"}


@dataclass(frozen=True)
class OptimizerChoice:
    algorithm: Algorithm
    settings: dict = field(default_factory=dict)  # option name -> value, all passed to the optimizer
    feasibility_tol: float = 1e-4  # scaled constraint tolerance the optimizer converges to

    @property
    def label(self) -> str:
        a = self.algorithm
        return a.name if a.library == "ipopt" else f"{a.library} {a.name}"

    def iterations_from_output(self, out_dir: Path | None) -> int | None:
        """The optimizer's own iteration count from its output file (None if it has none)."""
        a = self.algorithm
        if a.iterations is None or a.output_file is None or out_dir is None:
            return None
        path = Path(out_dir) / a.output_file[1]
        if not path.is_file():
            return None
        found = re.findall(a.iterations, path.read_text(errors="replace"))
        return int(found[-1]) if found else None


def _library_and_algorithm(opt) -> tuple[str, str]:
    return opt.library, (opt.algorithm.upper() or DEFAULT_ALGORITHM[opt.library])


def _check_available(a: Algorithm) -> None:
    if a.library == "ipopt":
        try:
            import cyipopt  # noqa: F401
        except ImportError:
            raise CaseError("optimize.library = 'ipopt' needs cyipopt, which is not installed here: "
                            + INSTALL["ipopt"] + "; or use library = \"scipy\"") from None
    elif a.library == "pyoptsparse":
        try:
            import pyoptsparse
        except ImportError:
            raise CaseError(f"optimize.library = 'pyoptsparse' (algorithm '{a.name}') needs pyOptSparse, "
                            "which is not installed here: " + INSTALL["pyoptsparse"]
                            + "; or use library = \"scipy\" or \"ipopt\"") from None
        try:
            pyoptsparse.OPT(a.name)
        except Exception as exc:  # pyOptSparse raises ImportError or its own Error for a missing build
            extra = f" ({a.note})" if a.note else ""
            raise CaseError(f"optimize.algorithm = '{a.name}': this pyOptSparse {pyoptsparse.__version__} "
                            f"was built without it{extra}: {exc}") from None


def _scipy_option_types(method: str) -> dict[str, str]:
    """Option name -> documented type ("float", "int", "bool", ...) of SciPy's ``method``, from
    the Options section of its documentation (``scipy.optimize.show_options``)."""
    from scipy.optimize import show_options
    text = show_options("minimize", method.lower(), disp=False).split("\nReturns\n")[0]
    return {name: kind.split(",")[0].strip()
            for name, kind in re.findall(r"^\s{0,4}(\w+)\s*:\s*(.*)$", text, flags=re.M)}


# SciPy's documented option types -> (Python types a TOML value may have, what to call them)
_SCIPY_TYPES = {"float": ((int, float), "a number"), "int": ((int,), "an integer"),
                "bool": ((bool,), "true or false"), "None or array_like": ((int, float), "a number")}


# SLSQP's options for its own finite differences, which it never takes here (the driver gives
# it the model's derivatives)
_SCIPY_OWN_DIFFERENCES = {"eps", "finite_diff_rel_step", "workers"}


def _typed(key: str, value, kinds: tuple, what: str, who: str):
    """``value`` if it is one of ``kinds`` (a TOML integer for a real becomes a real), else CaseError."""
    if isinstance(value, bool) != (bool in kinds) or not isinstance(value, kinds):
        raise CaseError(f"optimize.options.{key} = {value!r}: {who} expects {what}")
    return float(value) if float in kinds and not isinstance(value, bool) else value


def _check_scipy(name: str, options: dict) -> dict:
    """Each option's name and type against SciPy's documentation of ``name``."""
    documented = _scipy_option_types(name)
    documented.pop("disp", None)
    checked = {}
    for key, value in options.items():
        if key in _SCIPY_OWN_DIFFERENCES and key in documented:
            raise CaseError(f"optimize.options.{key}: SciPy {name} uses it only when it takes the derivatives "
                            "itself; tsto optimize gives it the model's (step: optimize.fd_step)")
        if key not in documented:
            raise CaseError(f"optimize.options.{key}: not an option of SciPy {name}; "
                            f"allowed: {', '.join(sorted(set(documented) - _SCIPY_OWN_DIFFERENCES))}")
        if documented[key] not in _SCIPY_TYPES:
            raise CaseError(f"optimize.options.{key}: SciPy {name} takes {documented[key]} there, "
                            "which a case file cannot give")
        kinds, what = _SCIPY_TYPES[documented[key]]
        checked[key] = _typed(key, value, kinds, what, f"SciPy {name}")
    return checked


@contextlib.contextmanager
def _c_stdout_to(path: Path):
    """Send the process's stdout (file descriptor 1, where IPOPT's C++ code prints) to ``path``."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(path, "wb") as fh:
        os.dup2(fh.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def _check_ipopt(options: dict) -> dict:
    """Each option set on a throw-away one-variable IPOPT problem: IPOPT rejects unknown names,
    wrong types and values out of range, and its message (with the allowed range) is quoted.
    A TOML integer given for a real option is retried as a real, true/false as "yes"/"no"."""
    import cyipopt

    class _One:
        def objective(self, x):
            return float(x[0] ** 2)

        def gradient(self, x):
            return 2.0 * x

    probe = cyipopt.Problem(n=1, m=0, problem_obj=_One(), lb=[-1.0], ub=[1.0])
    checked = {}
    with tempfile.TemporaryDirectory() as tmp:
        for key, value in options.items():
            if isinstance(value, bool):
                tries = ["yes" if value else "no"]
            elif isinstance(value, int):
                tries = [value, float(value)]
            else:
                tries = [value]
            log = Path(tmp) / "ipopt.txt"
            said = []
            for v in tries:
                try:
                    with _c_stdout_to(log):
                        probe.add_option(key, v)
                    checked[key] = v
                    break
                except TypeError:
                    said.append(log.read_text(errors="replace").strip())
            else:
                raise CaseError(f"optimize.options.{key} = {value!r}: IPOPT does not accept it: "
                                + " ".join(said[0].split()))
    return checked


def _check_pyoptsparse(name: str, options: dict) -> dict:
    """Each option through pyOptSparse's ``setOption`` (name and the type it lists); a TOML
    integer for a real option is given as a real, true/false only to a boolean one. The IPOPT
    options pyOptSparse does not list it passes to IPOPT unchecked: IPOPT checks those."""
    import pyoptsparse
    opt = pyoptsparse.OPT(name)
    types = {key: typ for key, (typ, _default) in opt.defaultOptions.items()}
    checked = {}
    for key, value in options.items():
        if key in types:
            kinds = types[key] if isinstance(types[key], tuple) else (types[key],)
            what = "a value of type " + " or ".join(t.__name__ for t in kinds)
            value = _typed(key, value, kinds + ((int,) if float in kinds else ()), what, f"pyOptSparse {name}")
        try:
            opt.setOption(key, value)
        except Exception as exc:
            text = " ".join(w for w in str(exc).split() if w != "|" and not w.startswith("+--"))
            raise CaseError(f"optimize.options.{key} = {value!r}: pyOptSparse {name} rejects it: {text}") from None
        checked[key] = value
    if name == "IPOPT":
        checked.update(_check_ipopt({k: v for k, v in checked.items() if k not in types}))
    return checked


def resolve_optimizer(opt) -> OptimizerChoice:
    """The checked optimizer of an ``[optimize]`` table (CaseError if unusable here)."""
    library, name = _library_and_algorithm(opt)
    key = f"{library}:{name}"
    if key not in ALGORITHMS:
        known = ", ".join(n.split(":")[1] for n in ALGORITHMS if n.startswith(library + ":"))
        raise CaseError(f"optimize.algorithm = '{opt.algorithm}': library = \"{library}\" offers {known}")
    a = ALGORITHMS[key]
    _check_available(a)
    ours = {a.max_iterations, a.tolerance, a.feasibility} - {None}
    if a.output_file is not None:
        ours.add(a.output_file[0])
    for k in opt.options:  # the case's own keys say these; one place for each
        if k in ours:
            raise CaseError(f"optimize.options.{k}: set by tsto optimize itself (from optimize.max_iterations, "
                            "optimize.tolerance or --out); use those keys")
    check = {"scipy": lambda o: _check_scipy(name, o), "ipopt": _check_ipopt,
             "pyoptsparse": lambda o: _check_pyoptsparse(name, o)}[library]
    user = check(dict(opt.options))
    settings = {a.max_iterations: opt.max_iterations, a.tolerance: opt.tolerance}
    if a.feasibility is not None:
        settings[a.feasibility] = opt.tolerance
    settings.update(user)
    return OptimizerChoice(algorithm=a, settings=settings, feasibility_tol=opt.tolerance)
