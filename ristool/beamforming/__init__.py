"""Beamforming primitives shared by the back ends (`methods/`) and the agent (`rl/`): closed-form precoders and
the WMMSE update; and the coordinate ascent of AO's independent reference (`coordinate_ascent`, for the benchmarks). They take effective channels as tensors and know nothing of configs or methods."""
