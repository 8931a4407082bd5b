"""The 5 GHz channel plan of several UAVs: one non-overlapping channel per UAV.

Each UAV is an access point on its own channel, so its UEs share only its
airtime.  The channels are 802.11's non-overlapping 5 GHz channels of one
width in UNII-1 to UNII-3 (all of them in ns-3.37's channel table, so the
scenario program can set them with ``ChannelSettings``), in this order; UAV k
gets the k-th.  The first of each width is ns-3's default channel for that
width (50 at 160 MHz), so one UAV keeps today's channel.  ns-3's UNII-4
channels (169-181, 167, 175, 171, 163) are left out: they overlap UNII-3's
or are not generally licensed.
"""

from __future__ import annotations

#: Non-overlapping 5 GHz channel numbers per width (MHz), in assignment order.
CHANNELS: dict[int, tuple[int, ...]] = {
    20: (36, 40, 44, 48, 52, 56, 60, 64, 100, 104, 108, 112, 116, 120, 124, 128, 132, 136,
         140, 144, 149, 153, 157, 161, 165),
    40: (38, 46, 54, 62, 102, 110, 118, 126, 134, 142, 151, 159),
    80: (42, 58, 106, 122, 138, 155),
    160: (50, 114),
}


class ChannelError(ValueError):
    """More UAVs than non-overlapping channels (or an unknown width)."""


def frequency_mhz(channel: int) -> int:
    """Centre frequency of a 5 GHz channel number (5000 + 5 N MHz)."""
    return 5000 + 5 * int(channel)


def channel_count(width_mhz: int) -> int:
    """How many UAVs can each have their own channel at this width."""
    return len(_channels(width_mhz))


def _channels(width_mhz: int) -> tuple[int, ...]:
    if width_mhz not in CHANNELS:
        raise ChannelError(f"channel width {width_mhz!r} MHz: choose one of "
                           f"{', '.join(str(w) for w in CHANNELS)}")
    return CHANNELS[width_mhz]


def assign_channels(k: int, width_mhz: int, co_channel: bool = False) -> list[int]:
    """The channel of each of k UAVs; ChannelError naming the limit and the fix when k
    exceeds the width's channel count (unless ``co_channel``: then channels repeat in
    order, which neither the optimiser's model nor ns-3 accounts for yet)."""
    chans = _channels(width_mhz)
    if k <= len(chans):
        return list(chans[:k])
    if not co_channel:
        narrower = [w for w in sorted(CHANNELS) if w < width_mhz and len(CHANNELS[w]) >= k]
        fix = (f"a narrower width (--channel-width {narrower[-1]}: {len(CHANNELS[narrower[-1]])} "
               "channels)" if narrower else "fewer UAVs")
        raise ChannelError(
            f"--uavs {k}: at {width_mhz} MHz there are only {len(chans)} non-overlapping "
            f"5 GHz channels ({', '.join(map(str, chans))}), one per UAV; use {fix}, or "
            "--co-channel to let UAVs share channels (co-channel interference is neither "
            "modelled by the optimiser nor simulated by ns-3 yet)")
    return [chans[i % len(chans)] for i in range(k)]


def describe(channels: list[int], width_mhz: int, co_channel: bool) -> dict:
    """The plan as written into the placement (``channel_plan``)."""
    return {"width_mhz": int(width_mhz), "band": "5GHz",
            "available": list(_channels(width_mhz)),
            "channels": [int(c) for c in channels],
            "frequencies_mhz": [frequency_mhz(c) for c in channels],
            "co_channel": bool(co_channel and len(set(channels)) < len(channels))}
