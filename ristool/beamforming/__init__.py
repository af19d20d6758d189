"""Beamforming primitives shared by the back ends (`methods/`) and the agent (`rl/`): closed-form precoders and
the WMMSE update. They take effective channels as tensors and know nothing of configs or methods."""
