"""``lieavg case``: the case file (sail and orbit): a template to start from, and its check."""

from __future__ import annotations

import argparse
from pathlib import Path

from lieavg.runtime.commands._common import print_json
from lieavg.runtime.errors import UsageError

NAME = "case"
HELP = "print the paper's case as a commented TOML (--template), or check one (--check FILE)"
ORDER = 5


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--template", action="store_true", help="print the paper's case as TOML")
    g.add_argument("--check", type=Path, metavar="FILE", help="validate a case file")
    p.add_argument("--json", action="store_true", help="with --check: one JSON object")


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.case import Case, template

    if args.template:
        if args.json:
            raise UsageError("--json goes with --check FILE")
        print(template(), end="")
        return 0
    case = Case.from_toml(args.check)
    case.warn()
    constants = case.constants().as_dict()
    if args.json:
        print_json({"case": case.to_dict(), "constants": constants, "warnings": case.warnings()})
        return 0
    from lieavg.runtime.commands.constants import format_table

    print(f"{args.check}: a valid case")
    print(case.to_toml(comments=False), end="")
    print("[derived constants]")
    print(format_table(constants))
    return 0
