# The paper's eq. 1 at the carrier: one LOS ray plus `rays` single-bounce NLOS rays, each with reflection loss.
name: multiray
rays: 4
reflection_loss_db: 10.0
scatter_margin_m: 2.0
