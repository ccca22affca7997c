"""Command line: ``fenics-kl run [SCENE] [--out DIR]`` and ``fenics-kl describe SCENE``.

Exit codes: 0 done (also a resume with nothing left to do); 1 the analysis failed, or the
output folder was refused (in use by another run, holding other results, no resumable state
for this scene), with nothing written; 2 bad input: one line on stderr naming the file, the
key and what is allowed, no traceback; 3 a path run reached ``max_steps`` before the stop
criterion its scene asks for (its results are complete up to there: raise ``max_steps`` and
``--resume``); 130 interrupted (a first Ctrl-C stops a path run after its current step).
"""

from __future__ import annotations

import argparse
import logging
import sys
from importlib import resources
from pathlib import Path

from fenics_kl.scene import SceneError, load_scene, parse_scene

DEFAULT_SCENE = "default.toml"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fenics-kl", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="compute a scene and write its results")
    run.add_argument("scene", nargs="?", help="scene TOML file (default: the embedded scene)")
    run.add_argument("--out", default=None, help="output folder (default: results/NAME)")
    run.add_argument("--resume", metavar="DIR", default=None,
                     help="continue the interrupted path run saved in DIR (its output folder)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the results the output folder holds (else refused)")
    level = run.add_mutually_exclusive_group()
    level.add_argument("-q", "--quiet", action="store_true", help="errors only")
    level.add_argument("-v", "--verbose", action="store_true",
                       help="every step, Newton (SNES) iterations and time per phase")
    describe = commands.add_parser("describe", help="what a scene builds, without solving")
    describe.add_argument("scene", nargs="?")
    return parser


def _read(path: str | None):
    if path is not None:
        return load_scene(path)
    import tomllib

    text = resources.files("fenics_kl").joinpath("data", DEFAULT_SCENE).read_text()
    return parse_scene(tomllib.loads(text), f"<embedded {DEFAULT_SCENE}>")


def _configure_logging(out: Path, quiet: bool, verbose: bool, rank: int,
                       append: bool = False) -> None:
    logger = logging.getLogger("fenics_kl")
    logger.setLevel(logging.DEBUG)
    logger.handlers.clear()
    if rank != 0:
        logger.addHandler(logging.NullHandler())
        return
    console = logging.StreamHandler(sys.stdout)
    console.setLevel(logging.ERROR if quiet else logging.DEBUG if verbose else logging.INFO)
    console.setFormatter(logging.Formatter("%(message)s"))
    logger.addHandler(console)
    out.mkdir(parents=True, exist_ok=True)
    logfile = logging.FileHandler(out / "run.log", mode="a" if append else "w")
    logfile.setLevel(logging.DEBUG)
    logfile.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    logger.addHandler(logfile)


#: exit code of a path run that reached max_steps before its stop criterion
INCOMPLETE = 3


def _verbose_solvers() -> None:
    """``-v``: every SNES iteration of the path correctors (PETSc's monitor, printed by
    rank 0; static Newton iterations are logged by the analysis)."""
    from petsc4py import PETSc

    options = PETSc.Options()
    if not options.hasName("continuation_snes_monitor"):
        options.setValue("continuation_snes_monitor", "")


def _stop_after_the_step() -> None:
    """A first Ctrl-C (SIGINT) stops a path run after its current step, with a checkpoint
    there; a second stops it at once (inside a solver callback, PETSc would turn the
    interrupt into a failed increment)."""
    import signal

    from fenics_kl.analyses import STOP_REQUESTED

    def handler(signum, frame):
        if STOP_REQUESTED.is_set():
            raise KeyboardInterrupt
        STOP_REQUESTED.set()

    signal.signal(signal.SIGINT, handler)


def _error(error: Exception | str) -> None:
    """The one line of a refused command (once under MPI: every rank raises the same)."""
    from mpi4py import MPI

    if MPI.COMM_WORLD.rank == 0:
        print(f"fenics-kl: {error}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from fenics_kl.analyses import AnalysisError
    from fenics_kl.output.state import FolderError, ResumeError

    folder = None
    try:
        if args.command == "run" and args.resume is not None:
            if args.overwrite:
                _error("--overwrite starts a new run and --resume continues one: give one "
                       "of them")
                return 2
            if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
                _error(f"--out {args.out} and --resume {args.resume} name different folders: "
                       "a resumed run writes into the folder it resumes (drop --out)")
                return 2
        scene = _read(args.scene)
        from mpi4py import MPI

        if args.command == "describe":
            from fenics_kl.describe import describe

            if MPI.COMM_WORLD.rank == 0:
                print(describe(scene))
            return 0
        from fenics_kl.analyses import claim_output, run_scene

        out = Path(args.resume or args.out or Path("results") / scene.name)
        resume = args.resume is not None
        # every check on the folder before anything is written into it
        folder = claim_output(scene, out, resume=resume, overwrite=args.overwrite)
        if folder.nothing_to_do is not None:
            if MPI.COMM_WORLD.rank == 0 and not args.quiet:
                print(f"fenics-kl: {out}: {folder.nothing_to_do}")
            incomplete = (folder.previous or {}).get("stop_criterion_met") is False
            return INCOMPLETE if incomplete else 0
        _configure_logging(out, args.quiet, args.verbose, MPI.COMM_WORLD.rank, resume)
        if scene.analysis == "path":
            _stop_after_the_step()
            if args.verbose:
                _verbose_solvers()
        summary = run_scene(scene, out, resume=resume, folder=folder)
    except SceneError as error:
        _error(error)
        return 2
    except KeyboardInterrupt:
        print("fenics-kl: interrupted; completed steps are in the output folder", file=sys.stderr)
        return 130
    except (AnalysisError, ResumeError, FolderError) as error:
        _error(error)
        return 1
    finally:
        if folder is not None:
            folder.release()
    if not summary["converged"]:
        print(f"fenics-kl: {summary.get('error', 'the analysis did not converge')}; "
              f"completed steps are in {out}", file=sys.stderr)
        return 1
    if summary.get("stop_criterion_met") is False:
        print(f"fenics-kl: reached max_steps = {summary['steps']} before the stop criterion "
              f"({summary['stop_criterion']}); the results in {out} stop short: raise [path] "
              f"max_steps in the scene and --resume {out} to go on", file=sys.stderr)
        return INCOMPLETE
    logging.getLogger("fenics_kl").info("results in %s", out)
    return 0
