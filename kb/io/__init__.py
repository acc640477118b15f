"""Data in and out: imports in every format, exports, the LINK RDF model as N-Quads, the raw LINK pickle, sensor readings."""
