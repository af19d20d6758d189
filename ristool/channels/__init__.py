"""Channel realizations: the two containers (`channel_set.py`), their draws from the config (`draw.py`), the
geometry, imperfect CSI and channel files."""

from ristool.channels.channel_set import ChannelSet

__all__ = ["ChannelSet"]
