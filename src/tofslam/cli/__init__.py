"""The ``tofslam`` command: one sub-command per stage.

Each stage's commands live in their own module here and are registered on the root app. The
commands only parse arguments, call the stage's app function, print a summary and set the exit
code; heavy imports happen inside the commands so ``tofslam --help`` is instant. Any
:class:`~tofslam.errors.TofslamError` becomes a one-line ``error: ...`` and exit code 2.
"""

from __future__ import annotations

import importlib
import sys

import typer

app = typer.Typer(
    name="tofslam",
    help="Drone localization with a few fixed time-of-flight sensors: simulate, emulate, SLAM, evaluate.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# The stage modules, in the order their commands appear in --help.
_COMMAND_MODULES = ("pipeline", "world", "simulate", "convert", "layout", "emulate", "calibrate", "slam", "evaluate", "study")

for _name in _COMMAND_MODULES:
    importlib.import_module(f"tofslam.cli.{_name}").register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning user errors into one line and exit code 2.

    Usage errors (unknown option, missing argument) are reported by typer itself with exit 2.
    """
    from tofslam.errors import TofslamError
    from tofslam.threads import one_blas_thread

    one_blas_thread()  # before any command imports numpy (see tofslam.threads)
    try:
        app(args=argv, prog_name="tofslam")
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except TofslamError as exc:
        typer.echo(f"error: {exc}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    return 0


def run() -> None:  # pragma: no cover - console script shim
    sys.exit(main())
