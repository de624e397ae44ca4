"""The one runner of every offline tool: bad input is one ``error:`` line, exit status 2."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

#: Exit status for bad input (argparse's convention).
EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one ``error: ...`` line on stderr, status 2."""

    def error(self, message: str) -> NoReturn:
        print(f'error: {message} (see {self.prog} --help)', file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def run_cli(body: Callable[[Sequence[str] | None], int],
            argv: Sequence[str] | None) -> int:
    """Run a tool's body; bad input is reported as one line and status 2, no traceback.

    The project's errors (SlungSimError and SlungVisionError both derive from
    ValueError) and OSError (a missing input, an unwritable output) count as bad input.
    """
    try:
        return body(argv)
    except SystemExit as done:
        # argparse's --help (0) and usage errors (2): returned, so main() always returns.
        return done.code if isinstance(done.code, int) else EXIT_BAD_INPUT
    except (ValueError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print('error: interrupted', file=sys.stderr)
        return 130
