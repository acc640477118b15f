"""The outside world: perception outputs, language commands, planners and the HTTP service.

- ``language/``: commands in English -> KB queries (lexicon from the ontology).
- ``perception/``: detector labels and scores, material probabilities, colors, binned readings ->
  readings with provenance, merged into one observation or query.
- ``planner/``: a home graph (networkx) and the search order that minimises expected travel.
- ``service``: the HTTP service (issue 10).

These adapters use only the public API of ``linkkb`` (``KnowledgeBase``, ``Query``, ``Distribution``)
and the ontology, never a reasoner's internals; nothing below them imports them.
"""
