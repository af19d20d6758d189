"""Channel realizations: the container, their generation from the config, and channel files."""

from ristool.channels.channel_set import ChannelSet

__all__ = ["ChannelSet"]
