"""Planning with the KB: the order of places to search that minimises the expected travel until the
object is found (``search_plan.py``), over a home graph built with networkx (``home.py``)."""

from .home import example_home, home_from_dict
from .search_plan import SearchPlan, expected_cost, plan_search

__all__ = ["SearchPlan", "example_home", "expected_cost", "home_from_dict", "plan_search"]
