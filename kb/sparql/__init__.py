"""SPARQL over the KB: read-only queries with a time limit, updates with validation, result formats, reasoner functions."""
