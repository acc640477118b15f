"""RDF stores behind one small interface: Oxigraph, rdflib in memory, a remote SPARQL store; the KB folder's locks, staging and recovery."""
