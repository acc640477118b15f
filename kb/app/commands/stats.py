"""``linkkb stats``: counts of a knowledge base (observations, objects, triples) and per role."""

from __future__ import annotations

import argparse

from linkkb.app.commands.common import add_data_arguments, add_store_arguments, open_kb, table

NAME = "stats"
HELP = "print counts of a knowledge base (default: the built-in world): totals and per role"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_data_arguments(p)
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    kb = open_kb(args)
    s = kb.stats()
    kb.close()
    print(table([["observations", s.observations], ["objects", s.objects], ["triples", s.triples],
                 ["observed triples", s.observed_triples], ["predicted triples", s.predicted_triples],
                 ["predictions", s.predictions]], [f"{s.schema} KB ({s.store})", "count"]))
    print()
    print(table([[r.role, r.observations, r.values_used, r.values] for r in s.roles],
                ["role", "observations", "values used", "values"]))
    return 0
