"""The ``hbr`` command. Each subcommand lives in its own module of this package and registers
itself through ``add_parser(subparsers)``; ``run(args)`` executes it."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import pkgutil
import sys

from hbr.errors import HbrError


def _subcommand_modules() -> list[str]:
    """Every module of this package that defines ``add_parser`` is a subcommand (sorted by name)."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def _version_text() -> str:
    import hbr

    info = hbr.build_info()
    core = ", ".join(f"{k} {v}" for k, v in info.items() if k not in ("hbr", "allocator"))
    return f"hbr {info['hbr']} (core: {core}; glibc heap thresholds: {info['allocator']})"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hbr",
        description="Human-bus-road coupled vibration and passenger comfort.",
    )
    parser.add_argument("--version", action="store_true", help="print versions of hbr and its core")
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="also log each stage's wall time (logging, DEBUG)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _subcommand_modules():
        importlib.import_module(f"hbr.cli.{name}").add_parser(sub)
    return parser


class _StderrHandler(logging.Handler):
    """hbr's log records on the current sys.stderr (looked up per record: tests and callers swap it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            print(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001 - logging must never break a command
            self.handleError(record)


@contextlib.contextmanager
def _logging_to_stderr(verbose: bool):
    """hbr's messages on stderr while a command runs: warnings, and with --verbose the stages' timings
    (DEBUG). Removed afterwards: a program calling main() keeps its own logging setup."""
    logger = logging.getLogger("hbr")
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG if verbose else logging.WARNING)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        print(_version_text())
        return 0
    if args.command is None:
        parser.print_help()
        return 2
    # Never a traceback: one line on stderr and a non-zero exit (2 bad input, 1 failed run, 130 Ctrl-C).
    try:
        with _logging_to_stderr(args.verbose):
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"hbr {args.command}: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:  # bad input (hbr.ResultFileError too): a message, not a traceback
        print(f"hbr {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable or missing paths
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"hbr {args.command}: error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except (HbrError, MemoryError, RecursionError) as exc:  # the run failed (divergence, too large ...)
        print(f"hbr {args.command}: failed: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 1


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
