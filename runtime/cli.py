"""The ``lieavg`` command line: one subcommand per module in ``lieavg.runtime.commands``.

Each command module defines ``NAME``, ``HELP``, ``ORDER`` (position in the help text),
``add_arguments(parser)`` and ``run(args) -> int``. Errors that the user can fix are raised as
``UsageError`` (or ``ParameterError``) and reported on one line of stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import re
import sys
from typing import NoReturn

from lieavg.runtime import commands as _commands
from lieavg.runtime.errors import UsageError


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # a value such as -1e-12 or -1e308 is a number, not an option (argparse's own pattern
        # knows no exponent)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message: str) -> NoReturn:  # one line, exit 2, no usage dump
        exc = UsageError(message)
        exc.prog = self.prog  # type: ignore[attr-defined]  # the command the line names
        raise exc


# The API's keywords and the command line's flags for them: the API's errors name keywords
# (``theta=nan``), and the CLI writes them back as its flags (``--theta nan``), here only.
CLI_FLAGS = {
    "j": "--j", "phi0": "--phi0", "theta": "--theta", "delta": "--delta", "J": "--action",
    "gg": "--gg", "eps_order": "--eps-order", "delta_rates": "--delta-rates",
    "theta_rates": "--theta-rates", "orders": "--orders", "order": "--order", "ics": "--ics",
    "years": "--years", "tol": "--tol", "model": "--model", "integrator": "--integrator",
    "resonance": "--resonance",
}  # fmt: skip
_KEYWORD = re.compile(r"(?<![\w-])(" + "|".join(sorted(CLI_FLAGS, key=len, reverse=True))
                      + r"|gravity_gradient)=('[^']*'|\S*)")  # fmt: skip


def in_cli_terms(message: str) -> str:
    """An error in the API's terms with each ``keyword=value`` as the command line's flag:
    ``--flag value``, ``--gg`` for gg=True, ``--no-gravity-gradient`` for its False."""

    def flag(m: re.Match) -> str:
        kw, value = m.group(1), m.group(2).strip("'")
        if kw == "gravity_gradient":
            return "--no-gravity-gradient" if value == "False" else "--gravity-gradient"
        if value == "True":
            return CLI_FLAGS[kw]
        return f"{CLI_FLAGS[kw]} {value}" if value else CLI_FLAGS[kw]

    return _KEYWORD.sub(flag, message)


def _command_modules() -> list:
    mods = [
        importlib.import_module(f"{_commands.__name__}.{info.name}")
        for info in pkgutil.iter_modules(_commands.__path__)
        if not info.name.startswith("_")
    ]
    return sorted((m for m in mods if hasattr(m, "NAME")), key=lambda m: (m.ORDER, m.NAME))


def build_parser() -> argparse.ArgumentParser:
    from lieavg.symbolic import __version__

    parser = _Parser(prog="lieavg", description="Lie-series averaging toolkit for a solar sail")
    parser.add_argument("--version", action="version", version=f"lieavg {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.add_argument(
            "--quiet", action="store_true", help="no progress bars (they show only on a terminal)"
        )
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    from lieavg.symbolic.parameters import ParameterError

    try:
        args = build_parser().parse_args(argv)
        from lieavg.symbolic.progress import set_default

        set_default(False if args.quiet else None)
        return int(args._run(args) or 0)
    except (UsageError, ParameterError) as exc:
        prog = getattr(exc, "prog", "lieavg")  # one prefix: "lieavg simulate: error: ..."
        print(f"{prog}: error: {in_cli_terms(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that stopped early (head, less)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # the environment, not the input: a cache others can write
        from lieavg.runtime.ccompile import CompilerError
        from lieavg.symbolic.derived_cache import UntrustedCacheError

        if isinstance(exc, CompilerError | UntrustedCacheError) and "\n" not in str(exc):
            print(f"lieavg: error: {exc}", file=sys.stderr)
            return 1
        raise
    except KeyboardInterrupt:
        print("lieavg: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
