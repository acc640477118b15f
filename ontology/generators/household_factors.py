"""The household world's network as factor tables over its two hubs: what its exact posterior
(``linkkb.reasoners.bayes``) multiplies, kept beside the network so that the reasoner names no role.

Given the class C, the object part has hub (C, material M, size bin Z) and the instance part hub
(C, activity A, room R); every other role is a child of one hub. For each role the table is
``P(value | hub)`` laid out ``[value, *hub]``; a hub's own roles (class, material, size; room) are
indicator tables. Continuous readings (price, weight, size) are marginalised into their bins under
the schema's fixed edges (``edges(role)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .household import ACTIVITIES, MULTI_ROLES, HouseholdWorld

STATE_ROLES = ("temperature", "fullness", "dampness", "cleanliness")     # children of (C, A)


@dataclass(frozen=True)
class HubFactors:
    shape_o: tuple[int, int, int]            # (class, material, size bin)
    shape_i: tuple[int, int, int]            # (class, activity, room)
    obj: dict[str, np.ndarray]               # role -> [value, *shape_o]
    inst: dict[str, np.ndarray]              # role -> [value, *shape_i]
    p_size: np.ndarray                       # P(size bin | class)
    multi_roles: tuple[str, ...]             # the multi-valued roles (sets of Bernoullis)


def hub_factors(w: HouseholdWorld, edges: Callable[[str], Sequence[float]]) -> HubFactors:
    """The household world's factor tables (the module docstring)."""
    nc, nm, nz = w.nc, len(w.values["material"]), 3
    na, nr = len(ACTIVITIES), len(w.values["room"])
    shape_o, shape_i = (nc, nm, nz), (nc, na, nr)
    one = np.ones(shape_o)
    obj = {
        "class": np.eye(nc)[:, :, None, None] * one,                                  # [v, c, m, z]
        "material": np.eye(nm)[:, None, :, None] * one,
        "transparency": np.broadcast_to(w.p_transparency.T[:, None, :, None], (3, *shape_o)),
        "color": np.broadcast_to(w.p_color.transpose(2, 0, 1)[..., None], (15, *shape_o)),
        "dimension": np.broadcast_to(w.p_dimension.transpose(2, 0, 1)[:, :, None, :], (10, *shape_o)),
        "physical_property": np.broadcast_to(w.p_physical_property.transpose(2, 0, 1)[..., None], (6, *shape_o)),
        "shape": np.broadcast_to(w.p_shape.T[:, :, None, None], (9, *shape_o)),
        "price": np.broadcast_to(w.reading_bins("price", edges("price")).transpose(2, 0, 1)[..., None],
                                 (3, *shape_o)),
        "weight": w.reading_bins("weight", edges("weight")).transpose(3, 0, 1, 2),
        "size": np.eye(nz)[:, None, None, :] * one,
    }
    one_i = np.ones(shape_i)
    inst = {role: np.broadcast_to(getattr(w, f"p_{role}").transpose(2, 0, 1)[..., None], (3, *shape_i))
            for role in STATE_ROLES}
    inst["room"] = np.eye(nr)[:, None, None, :] * one_i                                # [v, c, a, r]
    inst["location"] = w.p_location.transpose(3, 0, 2, 1)                            # [l, c, a, r]
    return HubFactors(shape_o, shape_i, obj, inst, w.reading_bins("size", edges("size")), tuple(MULTI_ROLES))
