"""The outside world: perception outputs, language commands and planners.

- ``language/``: commands in English -> KB queries (lexicon from the ontology).
- ``perception/``: detector labels and scores, material probabilities, colors, binned readings ->
  readings with provenance, merged into one observation or query.
- ``planner/``: a home graph (networkx) and the search order that minimises expected travel.

These adapters use only the public API of ``linkkb`` (``KnowledgeBase``, ``Query``, ``Distribution``)
and the ontology, never a reasoner's internals; only the front ends (``linkkb.app``: the CLI and
the HTTP service) import them, which ``tests/test_layers.py`` holds.
"""
