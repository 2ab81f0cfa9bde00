"""Entry point of the ``farmcover`` command.

Each command lives in its own module and is registered here. User mistakes raise
:class:`farmcover.errors.FarmcoverError`; :func:`main` prints them as one line ``error: ...`` and exits 2.
"""

from __future__ import annotations

import sys

import typer

from farmcover import __version__
from farmcover.errors import FarmcoverError

app = typer.Typer(
    name="farmcover",
    help="Plan and learn how a fleet of drones covers a farm field while cloud shadows drift across it.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"farmcover {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version."
    ),
) -> None:
    """farmcover: multi-drone coverage of real fields under moving cloud shadows."""


def _register() -> None:
    from farmcover.cli import validate

    validate.register(app)
    __import__("farmcover.cli.field_cmd", fromlist=["register"]).register(app)
    from farmcover.cli import train

    train.register(app)
    __import__("farmcover.cli.plan", fromlist=["register"]).register(app)
    __import__("farmcover.cli.evaluate", fromlist=["register"]).register(app)
    __import__("farmcover.cli.benchmark", fromlist=["register"]).register(app)


_register()


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (2 for user errors)."""
    try:
        # with standalone_mode=False click returns a typer.Exit's code instead of raising it
        code = app(args=argv, standalone_mode=False)
    except FarmcoverError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        print("error: aborted", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # click usage errors carry their own exit code
        # typer ≥ 0.29 vendors click as typer._click (no `click` package installed): match by interface
        format_message, exit_code = getattr(exc, "format_message", None), getattr(exc, "exit_code", None)
        if callable(format_message) and isinstance(exit_code, int):
            print(f"error: {format_message()}", file=sys.stderr)
            return exit_code
        raise
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
