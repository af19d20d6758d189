# BS at the origin, users on an arc at `distance` from it. RIS 1 stands beside the BS; a longer chain continues
# on the two walls of a corridor along the BS-user axis, its last RIS beside the users (docs/model.md, "Geometry").
# The keys and their defaults: ScenarioConfig in ristool/config/schema.py.

name: chain
