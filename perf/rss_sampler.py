#!/usr/bin/env python3
"""The job's memory on the node: the largest sum, over time, of the resident sets of every
process of one program (all MPI ranks of a run), sampled every INTERVAL seconds.

    perf/rss_sampler.py NAME MATCH OUT_FILE [INTERVAL] &   ... run the job ...;  kill %1

NAME: the processes' command name (/proc/PID/comm, e.g. polydem or lmp); MATCH: a string their
command line contains (the run's deck or output directory), so that other runs of the same
program on the machine are not counted ('' counts every process named NAME). Runs until SIGTERM or
SIGINT, then writes to OUT_FILE one line: "peak_sum_bytes=B peak_processes=K samples=S", the
largest sum of VmRSS seen and how many processes it summed. Each rank's own high-water mark
(getrusage, polydem's `memory:` line) is exact but the ranks need not peak at the same time:
the sum of those marks bounds this sum from above. A spike shorter than INTERVAL can be missed.
"""
import os
import signal
import sys
import time


def resident_bytes(name, match):
    total, count = 0, 0
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/comm") as f:
                if f.read().strip() != name:
                    continue
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if match.encode() not in f.read():
                    continue
            with open(f"/proc/{pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) * 1024
                        count += 1
                        break
        except OSError:  # the process ended while we read it
            continue
    return total, count


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    name, match, out = sys.argv[1], sys.argv[2], sys.argv[3]
    interval = float(sys.argv[4]) if len(sys.argv) > 4 else 0.01
    peak, peak_count, samples = 0, 0, 0
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    while not stop:
        total, count = resident_bytes(name, match)
        samples += 1
        if total > peak:
            peak, peak_count = total, count
        time.sleep(interval)
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write(f"peak_sum_bytes={peak} peak_processes={peak_count} samples={samples}\n")
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
