"""Generators of worlds: Bayesian networks over a schema whose exact posterior is known.

``household``: the built-in household world with LINK's vocabulary (shipped as
``ontology/data/household.jsonl``). ``family``: random worlds drawn from a seed, with their own
vocabularies, in two families (DEV to choose on, TEST to report on). ``products``: worlds of another
construction (a tree of role dependencies given the class, LINK's role names), DEV and TEST too. The ``bayes`` reasoner is
their exact posterior, the ceiling no learned reasoner can beat.
"""
