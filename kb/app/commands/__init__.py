"""Subcommands of the ``linkkb`` CLI, one module each (see ``linkkb.app.cli``)."""

COMMANDS = ["demo", "import_", "export", "sparql", "stats", "reasoners", "train", "ask", "find", "infer", "evaluate", "serve", "console"]
