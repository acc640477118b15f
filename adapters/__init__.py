"""The outside world: perception outputs, language commands, planners and the HTTP service.

These adapters use only the public API of ``linkkb`` (``KnowledgeBase``, ``Query``, ``Distribution``),
never a reasoner's internals. They are built in later issues, on the API the foundation settled.
"""
