"""``linkkb reasoners``: every reasoner the registry found (built-in and third-party plugins), then
every plugin that failed to load, with its error."""

from __future__ import annotations

import argparse
import json

from linkkb.app.commands.common import table

NAME = "reasoners"
HELP = "list the available reasoners (name, version, package, description) and any broken plugins"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the lists as JSON")


def run(args: argparse.Namespace) -> int:
    from linkkb.reasoners.registry import available, broken_plugins

    infos, broken = available(), broken_plugins()
    if args.json:
        print(json.dumps({"reasoners": [{"name": i.name, "version": i.version, "package": i.package,
                                         "description": i.description} for i in infos],
                          "broken": [{"name": b.name, "package": b.package, "error": b.error} for b in broken]},
                         indent=2))
        return 0
    print(table([(i.name, i.version, i.package, i.description) for i in infos],
                ("name", "version", "package", "description")))
    if broken:
        print(f"\nbroken plugins ({len(broken)}, skipped; the reasoners above still work):")
        print(table([(b.name, b.package, b.error) for b in broken], ("plugin", "package", "error")))
    return 0
