"""The ``tsto`` command.

Exit codes: 0 success, 2 bad case file (message on stderr), 1 analysis failure.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .case import CaseError, load_case


def _out_dir(args, config) -> Path:
    return Path(args.out) if args.out else Path("out") / config.case.name


def _single_case(driver_name: str):
    """A subcommand running one driver of tsto_mdo.drivers.run_case on one case."""
    def command(args) -> int:
        from .drivers import run_case as drivers
        config = load_case(args.case)
        result = getattr(drivers, driver_name)(config, _out_dir(args, config))
        print(result.report)
        print(f"\nsummary written to {result.summary_path}")
        if result.error:  # run_case records an analysis failure instead of raising
            print(f"error: {result.error}", file=sys.stderr)
            return 1
        return 0
    return command


_cmd_run = _single_case("run_case")
_cmd_vehicle = _single_case("run_vehicle")
_cmd_aero = _single_case("run_aero")


def _cmd_n2(args) -> int:
    from .drivers.run_case import write_n2
    config = load_case(args.case)
    path = write_n2(config, _out_dir(args, config))
    print(f"N2 diagram written to {path}")
    return 0


def _cmd_optimize(args) -> int:
    from .drivers.optimize import optimize
    config = load_case(args.case)
    result = optimize(config, _out_dir(args, config))
    print(result.report)
    return 0 if result.success else 1


def _cmd_close(args) -> int:
    from .drivers.close import close
    config = load_case(args.case)
    result = close(config, _out_dir(args, config), free_ascent=args.free_ascent)
    print(result.report)
    # "closed" and "cannot close" are both results; an analysis failure of the design is not
    return 1 if "error" in result.optimization.summary else 0


def _cmd_doe(args) -> int:
    from .drivers.doe import DoeError, report, run_doe
    config = load_case(args.case)
    out = Path(args.out) if args.out else Path("out") / config.case.name / "doe"
    try:
        result = run_doe(config, out, procs=args.procs, fresh=args.fresh, hostfile=args.hostfile,
                         limit=args.limit, progress=not args.quiet)
    except DoeError as exc:
        print(f"tsto: bad [doe] table: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"\ntsto: {exc}", file=sys.stderr)
        return 130
    print(report(result))
    return 0


def _cmd_reproduce(args) -> int:
    from .drivers.reproduce import reproduce
    try:
        result = reproduce(studies_dir=args.studies, report_path=args.report, out_root=args.out,
                           procs=args.procs, resume=args.resume,
                           only=set(args.only) if args.only else None)
    except KeyboardInterrupt as exc:
        print(f"\ntsto: {exc}", file=sys.stderr)
        return 130
    print(result.summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tsto", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, func, help_text):
        p = sub.add_parser(name, help=help_text)
        p.add_argument("case", help="case file (TOML)")
        p.add_argument("--out", help="output folder (default out/<case name>/)")
        p.set_defaults(func=func)
        return p

    add("run", _cmd_run, "run the whole mission and write summary.json and plots")
    add("vehicle", _cmd_vehicle, "run the vehicle model alone (quick sizing)")
    add("aero", _cmd_aero, "build the aerodynamic tables, write CSV, plots and summary")
    add("n2", _cmd_n2, "write OpenMDAO's N2 diagram of the model")
    add("optimize", _cmd_optimize, "optimise the case's [optimize] design variables")
    cl = add("close", _cmd_close, "close the design: least upper-stage PMF, back on the runway, in orbit")
    cl.add_argument("--free-ascent", action="store_true",
                    help="also free the first-stage ascent law (pull-up Mach and extra alpha)")
    doe = add("doe", _cmd_doe, "run (or resume) the case's [doe] sweep: results.csv and plots")
    doe.add_argument("--procs", type=int, default=1, help="MPI processes (re-launches under mpirun)")
    doe.add_argument("--hostfile", help="MPI host file (cluster runs), passed to mpirun")
    doe.add_argument("--fresh", action="store_true", help="discard earlier records instead of resuming")
    doe.add_argument("--limit", type=int, help="run at most this many pending cases, then stop")
    doe.add_argument("--quiet", action="store_true", help="no progress bar")
    rep = sub.add_parser("reproduce", help="run the thesis studies, write reports/reproduction.md")
    rep.add_argument("--studies", default="cases/studies", help="folder of study case files")
    rep.add_argument("--report", default="reports/reproduction.md", help="report to write")
    rep.add_argument("--out", default="out/studies", help="folder of the sweeps' records")
    rep.add_argument("--procs", type=int, default=1, help="MPI processes per sweep")
    rep.add_argument("--resume", action="store_true", help="keep earlier records (default: rerun all)")
    rep.add_argument("--only", nargs="+", metavar="STUDY",
                     help="run only these studies (file stems of --studies, e.g. aspect_ratio)")
    rep.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CaseError as exc:
        print(f"tsto: bad case file: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # analysis failures: a readable reason, exit 1
        from openmdao.api import AnalysisError
        if isinstance(exc, AnalysisError):
            print(f"tsto: analysis failed: {exc}", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
