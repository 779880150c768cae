"""The ``fistool`` console script: the CLI, with an interrupt during its own start-up handled too.

Kept free of imports beyond the standard library's ``sys``, so that Ctrl-C while click and the
command's modules load is one line and exit code 130, not a traceback.
"""

from __future__ import annotations

import sys


def main() -> None:
    try:
        from fistool.cli import main as cli
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted during start-up\n")
        sys.exit(130)
    cli()
