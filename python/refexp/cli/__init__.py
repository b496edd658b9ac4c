"""The ``refexp`` command line: one module per command group (`describe`: describe, draw,
detect, clarify; `stream`: replay; `data`: scenes, annotate; `research`: train, eval,
evaluate-model, convert-keras; `ros`: ros, ros-setup), sharing the option groups of
`common`. Data goes to stdout, diagnostics to stderr; on error the exit code is 2 with a
one-line message."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import DetectorError, RefexpError
from . import data, describe, research, ros, stream

__all__ = ["main"]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="refexp",
        description="Unambiguous spatial referring expressions: 'the cup to the left of the book'.",
    )
    p.add_argument("--version", action="version", version=f"refexp {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for group in (describe, stream, data, research, ros):
        group.add(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        code: int = args.run(args)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        # The reader went away (`refexp replay ... | head`): stop quietly, as Unix tools do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except (RefexpError, DetectorError) as e:
        print(f"refexp: error: {e}", file=sys.stderr)
        return 2
    except ImportError as e:
        print(f"refexp: error: {e} (install the optional extra that provides it)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
