"""`ristool generate`: draw the configured channel realizations and write them to `channels.npz`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ristool.channels.channel_set import ChannelSet
from ristool.channels.files import channels_write
from ristool.channels.generate import generate_channels
from ristool.config.schema import RootConfig
from ristool.jobs.run_folder import config_document, default_run_dir, write_run_folder


@dataclass
class Generation:
    run_dir: Path
    channels: ChannelSet
    link_gains_db: dict[str, float]  # mean large-scale gain of each link, element to element
    direct_snr_db: float  # P_t beta_W / sigma^2: one BS antenna to one user, all power, no array gain


def mean_link_gains_db(channels: ChannelSet) -> dict[str, float]:
    """Mean large-scale gain (dB) of every link recorded at generation (`gain_*` extras)."""
    gains = {}
    for key, value in channels.extras.items():
        if key.startswith("gain_"):
            values = np.asarray(value, dtype=float)
            positive = values[values > 0]
            if positive.size:
                gains[key.removeprefix("gain_")] = float(10 * np.log10(positive.mean()))
    return gains


def generate(cfg: RootConfig, overrides: list[str]) -> Generation:
    channels = generate_channels(cfg)
    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("generate")
    write_run_folder(
        run_dir,
        {"channels.npz": channels_write(channels, "channels.npz")},
        config_document(cfg, overrides, "cpu"),
    )
    gains = mean_link_gains_db(channels)
    snr = 10 * np.log10(channels.pt_w / channels.noise_w) + gains["W"]
    return Generation(run_dir=run_dir, channels=channels, link_gains_db=gains, direct_snr_db=float(snr))
