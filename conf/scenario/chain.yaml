# BS at the origin, users on an arc at `distance` from it. RIS 1 stands beside the BS; a longer chain continues
# on the two walls of a corridor along the BS-user axis, its last RIS beside the users (docs/model.md, "Geometry").
name: chain
distance_m: ${distance}
user_half_width_m: 1.0
ris_offset_m: 1.5
first_ris_x_m: 0.5
first_ris_y_m: -0.5
max_ris: 64
last_ris: users       # users | halfway | fixed: where the last RIS of a chain of I >= 2 stands
last_ris_x_m: 5.0     # last_ris=fixed: its distance along the corridor (m)
user_clutter_db_per_m: 2.0
direct_blockage_db: 0.0
user_hops: null
