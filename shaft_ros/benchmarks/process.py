"""Measuring other processes from a benchmark."""

import os


def cpu_seconds(pid):
    """utime + stime [s] of process ``pid`` (fields 14 and 15 of /proc/pid/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
