"""Command line: ``fenics-kl run [SCENE] [--out DIR]`` and ``fenics-kl describe SCENE``.

Bad input ends with one line on stderr naming the file, the key and what is allowed, and
exit code 2; no traceback.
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
    level = run.add_mutually_exclusive_group()
    level.add_argument("-q", "--quiet", action="store_true", help="errors only")
    level.add_argument("-v", "--verbose", action="store_true", help="Newton iterations too")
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from fenics_kl.output.state import ResumeError

    try:
        scene = _read(args.scene)
        from mpi4py import MPI

        if args.command == "describe":
            from fenics_kl.describe import describe

            if MPI.COMM_WORLD.rank == 0:
                print(describe(scene))
            return 0
        from fenics_kl.analyses import run_scene

        out = Path(args.resume or args.out or Path("results") / scene.name)
        _configure_logging(out, args.quiet, args.verbose, MPI.COMM_WORLD.rank, args.resume)
        summary = run_scene(scene, out, resume=args.resume is not None)
    except SceneError as error:
        print(f"fenics-kl: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fenics-kl: interrupted; completed steps are in the output folder", file=sys.stderr)
        return 130
    except ResumeError as error:
        print(f"fenics-kl: {error}", file=sys.stderr)
        return 1
    if not summary["converged"]:
        print(f"fenics-kl: {summary.get('error', 'the analysis did not converge')}; "
              f"completed steps are in {out}", file=sys.stderr)
        return 1
    logging.getLogger("fenics_kl").info("results in %s", out)
    return 0
