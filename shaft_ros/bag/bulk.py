"""Bulk reading: every message of one topic as a numpy byte matrix, straight from the indexed chunks.

The per-message path (mcap record objects, a heap merge, one Python object per message) costs ~5 us a
message, so an hour of the node's output (14 M messages) takes over a minute. Here each chunk is
decompressed once, a compiled scan locates its Message records, and numpy gathers the payloads of the
wanted channel. It needs an indexed file and messages of one size per topic (what one publisher of a
fixed layout sends); otherwise the caller uses the per-message path.
"""

import numpy as np
from mcap.stream_reader import get_chunk_data_stream
from numba import njit

_MESSAGE = 0x05
_MESSAGE_HEAD = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


@njit(cache=True)
def scan_messages(buf, wanted, start_ns, end_ns):
    """Message records of the channels flagged in ``wanted`` (bool, indexed by channel id) with log time in
    [start_ns, end_ns] in a decompressed chunk ``buf`` (uint8): (payload offsets, payload lengths, channel
    ids, log times [ns]) as int64 arrays."""
    n_max = buf.size // (9 + _MESSAGE_HEAD) + 1
    offsets = np.empty(n_max, np.int64)
    lengths = np.empty(n_max, np.int64)
    channels = np.empty(n_max, np.int64)
    times = np.empty(n_max, np.int64)
    n = 0
    pos = 0
    while pos + 9 <= buf.size:
        length = 0
        for k in range(8):
            length |= np.int64(buf[pos + 1 + k]) << (8 * k)
        body = pos + 9
        if buf[pos] == _MESSAGE and length >= _MESSAGE_HEAD:
            ch = np.int64(buf[body]) | (np.int64(buf[body + 1]) << 8)
            t = 0
            for k in range(8):
                t |= np.int64(buf[body + 6 + k]) << (8 * k)
            if wanted[ch] and start_ns <= t <= end_ns:
                offsets[n] = body + _MESSAGE_HEAD
                lengths[n] = length - _MESSAGE_HEAD
                channels[n] = ch
                times[n] = t
                n += 1
        pos = body + length
    return offsets[:n], lengths[:n], channels[:n], times[:n]


@njit(cache=True)
def gather(buf, offsets, size):
    """Rows of ``size`` bytes of ``buf`` starting at ``offsets``: an (n, size) uint8 matrix."""
    out = np.empty((offsets.size, size), np.uint8)
    for i in range(offsets.size):
        out[i, :] = buf[offsets[i]:offsets[i] + size]
    return out


def channel_matrices(mcap_file, channels, start_ns, end_ns, on_chunk=lambda: None):
    """{channel id: list of (log times [ns] (n,), payloads (n, size) uint8), one per chunk in file order, or
    None when that channel's messages are not all of one size} over the indexed chunks of ``mcap_file`` (a
    reader.McapFile); each chunk is decompressed once. Raises on a damaged chunk."""
    wanted = np.zeros(65536, np.bool_)
    wanted[list(channels)] = True
    parts = {ch: ([], []) for ch in channels}
    sizes = {}
    for c in mcap_file.chunks:
        if not c.channel_ids & set(channels) or c.end_ns < start_ns or c.start_ns > end_ns:
            continue
        stream, length = get_chunk_data_stream(mcap_file.read_chunk(c), validate_crc=True)
        buf = np.frombuffer(stream.read(length), np.uint8)
        offsets, lengths, chans, t = scan_messages(buf, wanted, start_ns, end_ns)
        on_chunk()
        for ch in channels:
            mine = chans == ch
            if not mine.any() or parts[ch] is None:
                continue
            size = sizes.setdefault(ch, int(lengths[mine][0]))
            if np.any(lengths[mine] != size):
                parts[ch] = None
                continue
            parts[ch][0].append(t[mine])
            parts[ch][1].append(gather(buf, offsets[mine], size))
    return {ch: None if p is None else list(zip(*p)) for ch, p in parts.items()}
