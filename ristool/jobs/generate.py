"""`ristool generate`: draw the configured channel realizations and write them to `channels.npz`.

With `speed_m_s`, the file also holds the moving sequence (`channels.sequence`), T = motion.duration_ms /
motion.interval_ms + 1 steps: `times_s` [T] and the links that end at a user at every step, `W_t` [T, R, K, M]
and `Gi_t` [T, R, K, N_i]; W and Gi are step 0 (the static draw), H_i stand still.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ristool.channels.channel_set import ChannelSet
from ristool.channels.draw import draw_channels
from ristool.channels.files import channels_writer
from ristool.channels.nodes import user_hops
from ristool.channels.sequence import draw_sequence, sequence_steps
from ristool.config.schema import RootConfig
from ristool.errors import RistoolError
from ristool.jobs.run_folder import config_document, run_dir_of, write_run_folder

CHANNEL_FILE = "channels.npz"


@dataclass
class Generation:
    run_dir: Path
    channel_set: ChannelSet
    link_gains_db: dict[str, float]  # mean large-scale gain of each link, element to element
    direct_snr_db: float  # P_t beta_W / sigma^2: one BS antenna to one user, all power, no array gain

    @property
    def summary(self) -> dict[str, object]:
        """What `ristool generate` prints: the sizes, the noise, each link's mean gain and the direct SNR."""
        s = self.channel_set
        out: dict[str, object] = {
            "realizations": s.realizations,
            "antennas (M)": s.antennas,
            "users (K)": s.users,
            "RIS elements": ", ".join(map(str, s.elements)) or "-",
            "noise_w": s.noise_w,
        }
        out.update({f"mean gain {link} (dB)": value for link, value in self.link_gains_db.items()})
        out["direct SNR, 1 antenna (dB)"] = self.direct_snr_db
        out["file"] = str(self.run_dir / CHANNEL_FILE)
        return out


def mean_link_gains_db(channel_set: ChannelSet) -> dict[str, float]:
    """Mean large-scale gain (dB) of every link recorded at generation (`gain_*` extras)."""
    gains = {}
    for key, value in channel_set.extras.items():
        if key.startswith("gain_"):
            values = np.asarray(value, dtype=float)
            positive = values[values > 0]
            if positive.size:
                gains[key.removeprefix("gain_")] = float(10 * np.log10(positive.mean()))
    return gains


SEQUENCE_LIMIT_BYTES = 8 * 2**30  # the most a written moving sequence may hold: 8 GiB, or half the memory


def sequence_limit_bytes() -> int:
    """The most a moving sequence may hold in memory and in its file: `SEQUENCE_LIMIT_BYTES`, or half this
    machine's memory where that is less."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return SEQUENCE_LIMIT_BYTES
    return min(SEQUENCE_LIMIT_BYTES, memory // 2)


def user_link_bytes(cfg: RootConfig) -> int:
    """The bytes one step of the moving sequence holds, as drawn (complex128): the users' links of every
    realization, W [R, K, M] and G_i [R, K, N_i] for each RIS that serves a user (`scenario.user_hops`)."""
    s = cfg.system
    serving = len({h for h in user_hops(cfg) if h > 0})
    return 16 * cfg.profile.realizations * s.users * (s.antennas + serving * s.elements)


def check_sequence_size(cfg: RootConfig, steps: int) -> None:
    """Refuse, before anything is drawn, a sequence whose user links over `steps` steps ([T, R, K, M] and
    [T, R, K, N_i], complex) would exceed `sequence_limit_bytes`: one line naming motion.duration_ms, the steps,
    the size it would take, the limit and the longest duration that fits."""
    per_step = user_link_bytes(cfg)
    needed, limit = steps * per_step, sequence_limit_bytes()
    if needed <= limit:
        return
    longest_ms = max(0, limit // per_step - 1) * cfg.motion.interval_ms
    fits = (
        f"expected motion.duration_ms <= {longest_ms:g} at this motion.interval_ms (or fewer profile.realizations)"
        if limit >= per_step
        else f"one step alone holds {per_step / 2**30:,.1f} GiB: expected fewer profile.realizations"
    )
    raise RistoolError(
        f"motion.duration_ms={cfg.motion.duration_ms:g}: the moving sequence would hold {steps:,} steps of "
        f"{cfg.motion.interval_ms:g} ms, {needed / 2**30:,.1f} GiB of user links, beyond the {limit / 2**30:.1f} GiB "
        f"that generate writes; {fits}"
    )


def sequence_set(cfg: RootConfig) -> ChannelSet:
    """Step 0 of the moving sequence, with every step's user links as extras (`times_s`, `W_t`, `Gi_t`), after
    `check_sequence_size`, which runs before the first draw."""
    check_sequence_size(cfg, sequence_steps(cfg.motion.interval_ms, cfg.motion.duration_ms))
    sequence = draw_sequence(cfg)
    steps = [sequence.at(n) for n in range(sequence.steps)]
    extras = {"times_s": sequence.times_s, "W_t": np.stack([step.W for step in steps])}
    for i, g in enumerate(sequence.static.G, start=1):
        if g is not None:
            extras[f"G{i}_t"] = np.stack([np.asarray(step.G[i - 1]) for step in steps])
    return replace(sequence.static, extras={**sequence.static.extras, **extras})


def generate(cfg: RootConfig, overrides: list[str]) -> Generation:
    """Draw the configured realizations (with `speed_m_s`, the whole moving sequence) and write channels.npz; the
    run folder and the sequence's size are checked before the first draw."""
    run_dir = run_dir_of(cfg, "generate")
    channel_set = draw_channels(cfg) if cfg.speed_m_s is None else sequence_set(cfg)
    write_run_folder(
        run_dir,
        {CHANNEL_FILE: channels_writer(channel_set, CHANNEL_FILE)},
        config_document(cfg, overrides, "cpu"),
    )
    gains = mean_link_gains_db(channel_set)
    snr = 10 * np.log10(channel_set.pt_w / channel_set.noise_w) + gains["W"]
    return Generation(run_dir=run_dir, channel_set=channel_set, link_gains_db=gains, direct_snr_db=float(snr))
