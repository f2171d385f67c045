"""The ``caftrack`` command line: ``track``, ``train``, ``score``, ``bench``, ``report``, ``export``, ``vot``,
``trackers``.

Each sub-command lives in its own module and is imported only when it runs, so that
``caftrack --help`` is fast. Errors that come from bad input (:class:`CaftrackError`) are
printed as one line on stderr with exit status 2; no traceback. So are click's usage errors (a
bad option value, a missing argument).
"""

from __future__ import annotations

import importlib
import sys

import click

from ..foundation.errors import CaftrackError

#: command name -> (module, function) implementing it
COMMANDS = {
    "track": ("caftrack.cli.track", "track"),
    "train": ("caftrack.cli.train", "train"),
    "score": ("caftrack.cli.score", "score"),
    "bench": ("caftrack.cli.bench", "bench"),
    "report": ("caftrack.cli.report", "report"),
    "vot": ("caftrack.cli.vot", "vot"),
    "export": ("caftrack.cli.export", "export"),
    "trackers": ("caftrack.cli.trackers", "trackers"),
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module, attr = COMMANDS[name]
        return getattr(importlib.import_module(module), attr)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="caftrack")
def cli() -> None:
    """CAF tracker (Xin, Du, Shi 2019) and OTB benchmark toolkit."""


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the CLI, turning CaftrackError into a one-line message and exit 2."""
    try:
        rv = cli.main(args=argv, prog_name="caftrack", standalone_mode=False)
    except CaftrackError as exc:
        click.echo(f"caftrack: error: {exc}", err=True)
        return 2
    except OSError as exc:  # e.g. an output path that cannot be written
        click.echo(f"caftrack: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("caftrack: aborted", err=True)
        return 130
    except click.exceptions.NoArgsIsHelpError as exc:  # bare `caftrack`: the help, as `caftrack -h` gives it
        exc.show()
        return 0 if exc.ctx is not None and exc.ctx.parent is None else exc.exit_code
    except click.UsageError as exc:  # a bad option value or a missing argument: one line too
        where = exc.ctx.command_path if exc.ctx is not None else "caftrack"
        msg = " ".join(exc.format_message().split())
        click.echo(f"caftrack: error: {msg} (see '{where} --help')", err=True)
        return exc.exit_code
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
