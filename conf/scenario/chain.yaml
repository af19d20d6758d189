# BS at the origin, users on an arc at `distance` from it, the chain of RISs on the two walls of a corridor along the BS-user axis:
# RIS 1 beside the BS, the last RIS beside the users, the others evenly between (docs/model.md, "Geometry").
name: chain
distance_m: ${distance}
user_spread_deg: 5.0
ris_offset_m: 1.5
first_ris_x_m: 0.5
max_ris: 64
user_clutter_db_per_m: 1.0
direct_blockage_db: 0.0
user_hops: null
