"""The household world's hand-written tables: the affinities of its Bayesian network (which
materials, colours, shapes, rooms and locations go with which class and activity), before the seeded
jitter that :class:`linkkb.ontology.generators.household.HouseholdWorld` adds.

They are data, not code, kept apart so that the generator reads as the network it draws from.
"""

MATERIALS = {  # P(material | class), before jitter
    "bottle": {"plastic": .5, "glass": .35, "metal": .15},
    "bowl": {"ceramic": .4, "porcelain": .25, "glass": .15, "plastic": .15, "wood": .05},
    "box": {"paper": .5, "plastic": .3, "wood": .15, "metal": .05},
    "brush": {"plastic": .6, "wood": .35, "metal": .05},
    "can": {"metal": .9, "plastic": .1},
    "cup": {"ceramic": .35, "porcelain": .2, "glass": .2, "plastic": .15, "paper": .1},
    "fork": {"metal": .7, "plastic": .2, "wood": .1},
    "ladle": {"metal": .55, "plastic": .25, "wood": .2},
    "pan": {"metal": .85, "ceramic": .15},
    "spatula": {"plastic": .45, "metal": .3, "wood": .25},
    "sponge": {"foam": .85, "plastic": .15},
}
TRANSPARENCY = {  # logits over (opaque, translucent, transparent) by material
    "glass": (-1, .5, 2.5), "plastic": (1, .3, 0), "paper": (2.5, 0, -3), "foam": (2.5, 0, -4),
    "metal": (5, -2, -5), "wood": (5, -2, -5), "ceramic": (4, -1, -5), "porcelain": (3, .5, -4),
}
COLOR_BY_MATERIAL = {
    "metal": {"silver": 4, "black": 2, "gold": 1, "bronze": 1},
    "glass": {"clear": 4.5, "blue": .5, "green": .5},
    "wood": {"brown": 4},
    "ceramic": {"white": 3, "colorful": 1.5, "blue": 1, "black": 1, "red": .5, "green": .5},
    "porcelain": {"white": 4, "colorful": 1, "blue": 1, "gold": .5},
    "plastic": {"red": 1.5, "blue": 1.5, "green": 1.5, "yellow": 1.5, "pink": 1, "purple": 1,
                "orange": 1, "black": 1.5, "white": 1.5, "colorful": 1, "clear": 1},
    "paper": {"white": 2.5, "brown": 2.5, "colorful": 1.5},
    "foam": {"yellow": 3, "green": 2, "blue": 1.5, "pink": 1, "orange": 1},
}
COLOR_BY_CLASS = {
    "sponge": {"yellow": 1, "green": 1}, "pan": {"black": 1.5}, "can": {"colorful": 1, "silver": 1},
    "box": {"brown": 1.5}, "bottle": {"clear": .5, "green": .5}, "brush": {"black": .5},
}
DIMENSION_BY_CLASS = {
    "bottle": {"narrow": 5, "deep": 4, "long": 4}, "bowl": {"wide": 5, "deep": 4, "shallow": 4},
    "box": {"wide": 4, "deep": 4, "big": 3}, "brush": {"long": 4, "thin": 4, "narrow": 4},
    "can": {"short": 4, "narrow": 4}, "cup": {"deep": 4, "narrow": 4, "short": 4},
    "fork": {"long": 5, "thin": 5, "narrow": 4}, "ladle": {"long": 5, "deep": 4},
    "pan": {"wide": 5, "shallow": 5, "thin": 4}, "spatula": {"long": 4, "thin": 5, "wide": 4},
    "sponge": {"thick": 5, "short": 4, "small": 3},
}
DIMENSION_BY_SIZE = {  # by size bin
    "small": {"small": 3, "short": 1, "thin": 1, "big": -3, "wide": -1},
    "medium": {},
    "large": {"big": 3, "long": 1, "wide": 1, "thick": 1, "small": -3},
}
PROPERTY_BY_MATERIAL = {
    "glass": {"fragile": 6, "hard": 6}, "ceramic": {"fragile": 6, "hard": 6.5},
    "porcelain": {"fragile": 7, "hard": 6}, "metal": {"hard": 8, "elastic": -1}, "wood": {"hard": 7},
    "plastic": {"hard": 5, "elastic": 4.5, "compressible": 3, "soft": 2},
    "paper": {"compressible": 6, "soft": 4, "absorbent": 4.5}, "foam": {"soft": 7, "compressible": 7,
                                                                       "absorbent": 5, "elastic": 5},
}
PROPERTY_BY_CLASS = {"sponge": {"absorbent": 3}, "brush": {"soft": 1, "elastic": 1},
                      "bottle": {"compressible": 1}, "box": {"compressible": .5}}
SHAPE_BY_CLASS = {
    "bottle": {"hollow": 7.5, "curved": 4.5, "straight": 3.5}, "bowl": {"hollow": 5.5, "curved": 7.5},
    "box": {"angular": 7.5, "hollow": 5, "flat": 3.5}, "brush": {"straight": 5.5, "irregular": 4.5},
    "can": {"hollow": 6.5, "curved": 4.5, "straight": 4.5}, "cup": {"hollow": 7, "curved": 5.5},
    "fork": {"forked": 8.5, "sharp": 5.5, "straight": 5}, "ladle": {"curved": 6.5, "hollow": 5, "blunt": 4.5},
    "pan": {"flat": 6.5, "hollow": 3.5, "curved": 3.5}, "spatula": {"flat": 6.5, "blunt": 5.5, "straight": 4.5},
    "sponge": {"irregular": 4.5, "angular": 4.5, "flat": 4.5, "blunt": 4.5},
}
PRICE = {"bottle": 8, "bowl": 9, "box": 5, "brush": 6, "can": 2, "cup": 8, "fork": 4, "ladle": 9,
          "pan": 25, "spatula": 7, "sponge": 2}
PRICE_MAT = {"ceramic": 1.1, "foam": .8, "glass": 1.15, "metal": 1.15, "paper": .7, "plastic": .85,
              "porcelain": 1.35, "wood": 1.05}
WEIGHT = {"bottle": .3, "bowl": .35, "box": .25, "brush": .1, "can": .4, "cup": .3, "fork": .05,
           "ladle": .15, "pan": 1.2, "spatula": .08, "sponge": .02}
WEIGHT_MAT = {"ceramic": 1.4, "foam": .3, "glass": 1.4, "metal": 1.3, "paper": .4, "plastic": .5,
               "porcelain": 1.3, "wood": .9}
SIDES = {"bottle": (.07, .07, .25), "bowl": (.16, .16, .07), "box": (.25, .2, .15), "brush": (.05, .04, .2),
          "can": (.07, .07, .11), "cup": (.08, .08, .1), "fork": (.025, .01, .19), "ladle": (.09, .05, .3),
          "pan": (.28, .28, .05), "spatula": (.07, .01, .3), "sponge": (.1, .07, .03)}
WEIGHT_BY_SIZE = (.6, 1., 1.6)       # weight multiplier of a small / medium / large object
READING_SD = {"price": .3, "weight": .3, "side": .2}

ACTIVITY = {  # P(activity | class) in ACTIVITIES order
    "bottle": (.30, .25, .05, .05, .10, .15, .10), "bowl": (.35, .25, .10, .10, .15, .05, 0),
    "box": (.55, .15, 0, 0, .10, .05, .15), "brush": (.40, .30, .10, .10, .10, 0, 0),
    "can": (.40, .20, 0, 0, .15, .15, .10), "cup": (.30, .30, .10, .10, .15, .05, 0),
    "fork": (.35, .25, .12, .10, .15, 0, .03), "ladle": (.45, .25, .10, .10, .10, 0, 0),
    "pan": (.40, .30, .10, .08, .12, 0, 0), "spatula": (.45, .25, .10, .10, .10, 0, 0),
    "sponge": (.20, .35, .10, .25, .10, 0, 0),
}
# logits of the mutable roles by activity (ACTIVITIES order) and class adjustments
TEMPERATURE_A = ((-3, 2, -3), (-1.5, 1, 0), (-2, .5, .5), (-3, 2, -1), (-2.5, 2, -1.5), (2.5, -.5, -5), (0, 1.5, -2))
TEMPERATURE_C = {"pan": (-1, 0, 1.5), "ladle": (-1, 0, 1), "spatula": (-1, 0, 1), "cup": (0, 0, .5),
                  "bowl": (0, 0, .3), "bottle": (.7, 0, -1), "can": (.7, 0, -1), "sponge": (0, .5, -1),
                  "brush": (0, .5, -1), "box": (0, .5, -1)}
FULLNESS_A = ((2, -1, 0), (-1.5, 1.2, 1.2), (3, -1, -3), (4, -2, -4), (1.5, 1, -2), (-2, .5, 2), (-2, .3, 2))
FULLNESS_C = {"can": (-1, -1, 2), "box": (0, 0, 1), "bottle": (0, .5, .8), "pan": (1, 0, -1)}
DAMPNESS_A = ((3.5, 0, -2), (1.5, 0, 0), (-3, .5, 3), (-2, 2, .5), (.5, 1, .5), (.5, 1.2, -.5), (2, 0, -1))
DAMPNESS_C = {"sponge": (-1.5, 1, 1), "brush": (-.3, .3, 0)}
CLEANLINESS_A = ((1.5, 1, -2.5), (0, 1, -.5), (-1, .5, 1.5), (2, .5, -3), (-3, 0, 2.5), (.5, 1.5, -1.5), (.5, 1, -1))
CLEANLINESS_C = {"sponge": (-1, .5, .8), "brush": (-1, .5, .8)}
HOME_ROOMS = {  # u[class, room] = 1 for these rooms, 0 otherwise
    "bottle": "kitchen dining_room living_room bedroom study garage balcony",
    "bowl": "kitchen dining_room living_room childs_room", "box": "closet garage study bedroom living_room kitchen",
    "brush": "bathroom laundry garage kitchen", "can": "kitchen garage balcony",
    "cup": "kitchen dining_room living_room study bedroom", "fork": "kitchen dining_room", "ladle": "kitchen",
    "pan": "kitchen", "spatula": "kitchen", "sponge": "kitchen bathroom laundry",
}
# names for groups of classes, used in the location table
CLASS_GROUPS = {"DISH": "bowl cup", "UTENS": "fork ladle spatula", "KITCH": "bowl cup fork ladle pan spatula",
                "ALL": "bottle bowl box brush can cup fork ladle pan spatula sponge"}
# location: (rooms, activities, classes); group names above expand
LOCATIONS = {
    "in_cabinet": ("kitchen dining_room garage", "stored", "ALL"),
    "in_upper_cabinet": ("kitchen", "stored", "bowl cup bottle can"),
    "in_lower_cabinet": ("kitchen", "stored", "pan bowl box bottle"),
    "in_pot_drawer": ("kitchen", "stored", "pan"),
    "in_utensil_drawer": ("kitchen", "stored", "UTENS"),
    "in_utensil_holder": ("kitchen", "stored in_use", "ladle spatula fork"),
    "in_drawer": ("kitchen bedroom study", "stored", "fork box brush"),
    "in_pantry": ("kitchen", "stored", "can box bottle bowl"),
    "in_china_cabinet": ("dining_room", "stored", "bowl cup"),
    "on_shelf": ("kitchen living_room bedroom garage", "stored", "ALL"),
    "on_counter": ("kitchen", "in_use waiting_dirty stored", "ALL"),
    "on_kitchen_island": ("kitchen", "in_use waiting_dirty", "KITCH bottle can"),
    "on_stove": ("kitchen", "in_use", "pan ladle spatula"),
    "on_stovetop": ("kitchen", "in_use waiting_dirty", "pan"),
    "in_oven": ("kitchen", "in_use stored", "pan bowl"),
    "in_microwave": ("kitchen", "in_use", "bowl cup"),
    "on_cutting_board": ("kitchen", "in_use", "fork spatula"),
    "in_sink": ("kitchen", "being_washed waiting_dirty", "KITCH sponge brush bottle"),
    "in_dishwasher": ("kitchen", "being_washed waiting_dirty", "KITCH bottle"),
    "on_dish_rack": ("kitchen", "drying", "KITCH"),
    "in_dish_drainer": ("kitchen", "drying", "KITCH"),
    "on_drying_mat": ("kitchen", "drying", "KITCH bottle"),
    "in_sink_cabinet": ("kitchen", "stored", "sponge brush bottle"),
    "in_fridge": ("kitchen", "chilled", "bottle can bowl cup box"),
    "in_freezer": ("kitchen garage", "chilled", "box bowl"),
    "on_fridge_top": ("kitchen", "stored", "box bottle"),
    "in_bread_box": ("kitchen", "stored", "box"),
    "in_trash_can": ("kitchen bathroom study bedroom", "waiting_dirty", "can box bottle sponge"),
    "in_recycling_bin": ("kitchen garage", "waiting_dirty", "can bottle box"),
    "on_spice_rack": ("kitchen", "stored", "bottle can"),
    "in_lunchbox": ("kitchen childs_room", "packed", "fork bottle box can"),
    "on_dining_table": ("dining_room kitchen", "in_use waiting_dirty", "DISH fork bottle can"),
    "on_sideboard": ("dining_room", "stored in_use", "bowl cup bottle"),
    "on_tray": ("dining_room living_room bedroom", "in_use waiting_dirty", "DISH fork bottle can"),
    "on_coffee_table": ("living_room", "in_use waiting_dirty", "cup bowl bottle can box"),
    "on_tv_stand": ("living_room", "stored", "box"),
    "on_sofa": ("living_room", "waiting_dirty in_use", "cup bowl bottle"),
    "on_mantel": ("living_room", "stored", "box cup"),
    "on_bookshelf": ("living_room study", "stored", "box cup"),
    "on_windowsill": ("living_room kitchen", "drying stored", "cup bottle sponge"),
    "on_desk": ("study bedroom", "in_use waiting_dirty", "cup bottle can box"),
    "in_desk_drawer": ("study", "stored", "box brush"),
    "in_pencil_cup": ("study", "stored", "brush"),
    "on_study_shelf": ("study", "stored", "box cup"),
    "in_filing_cabinet": ("study", "stored", "box"),
    "on_nightstand": ("bedroom", "in_use waiting_dirty", "cup bottle"),
    "in_nightstand_drawer": ("bedroom", "stored", "box brush"),
    "on_dresser": ("bedroom", "stored", "box brush"),
    "in_backpack": ("bedroom childs_room", "packed", "bottle box can fork"),
    "in_bag": ("bedroom closet living_room", "packed", "bottle box can brush"),
    "under_bed": ("bedroom childs_room", "stored", "box"),
    "on_bed": ("bedroom", "in_use", "box cup"),
    "in_toy_box": ("childs_room", "stored", "box bowl cup spatula"),
    "on_toy_shelf": ("childs_room", "stored", "box cup bowl"),
    "in_play_kitchen": ("childs_room", "in_use stored", "pan bowl cup spatula ladle fork"),
    "on_craft_table": ("childs_room", "in_use", "brush cup box"),
    "on_high_chair": ("childs_room dining_room", "in_use waiting_dirty", "bowl cup fork"),
    "in_bathroom_cabinet": ("bathroom", "stored", "brush bottle sponge box"),
    "on_bathroom_counter": ("bathroom", "in_use", "brush cup bottle"),
    "on_vanity": ("bathroom", "stored", "brush cup bottle"),
    "in_shower": ("bathroom", "in_use drying", "sponge brush bottle"),
    "on_shower_shelf": ("bathroom", "stored drying", "sponge bottle brush"),
    "in_bathtub": ("bathroom", "being_washed in_use", "sponge brush"),
    "on_bathtub": ("bathroom", "drying stored", "sponge brush bottle"),
    "on_towel_rack": ("bathroom", "drying", "sponge"),
    "on_toilet_tank": ("bathroom", "stored", "brush bottle box"),
    "in_laundry_sink": ("laundry", "being_washed waiting_dirty", "brush sponge bowl"),
    "on_laundry_shelf": ("laundry", "stored", "bottle box brush sponge"),
    "in_washing_machine": ("laundry", "being_washed", "sponge"),
    "on_washing_machine": ("laundry", "stored drying", "bottle box brush sponge"),
    "on_dryer": ("laundry", "drying stored", "sponge bottle brush"),
    "in_laundry_basket": ("laundry bedroom", "waiting_dirty", "sponge"),
    "in_utility_closet": ("laundry closet", "stored", "brush sponge bottle box"),
    "on_hook": ("laundry garage kitchen", "stored drying", "brush ladle spatula pan"),
    "on_closet_shelf": ("closet", "stored", "box bottle brush"),
    "in_storage_bin": ("closet garage", "stored", "box can bottle brush"),
    "in_wardrobe": ("closet bedroom", "stored", "box"),
    "in_shoe_cabinet": ("closet", "stored", "brush box"),
    "on_garage_shelf": ("garage", "stored", "can box bottle brush sponge"),
    "on_workbench": ("garage", "in_use waiting_dirty", "brush can box sponge"),
    "in_toolbox": ("garage", "stored", "brush"),
    "in_bucket": ("garage balcony laundry", "being_washed in_use", "sponge brush"),
    "on_pegboard": ("garage", "stored", "brush spatula"),
    "in_cooler": ("garage balcony", "chilled packed", "bottle can"),
    "in_crate": ("garage", "stored", "bottle can box"),
    "on_patio_table": ("balcony", "in_use waiting_dirty", "cup bowl bottle can fork"),
    "on_patio_chair": ("balcony", "in_use", "cup bottle"),
    "on_clothesline": ("balcony laundry", "drying", "sponge brush"),
    "on_grill": ("balcony", "in_use waiting_dirty", "pan spatula fork"),
    "in_planter": ("balcony", "stored", "can cup bowl"),
    "in_cooler_bag": ("balcony kitchen", "packed chilled", "bottle can box"),
}
