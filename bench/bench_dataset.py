"""Dataset rendering throughput: ``python bench/bench_dataset.py [--images N] [--workers 1,2]``.

A thin wrapper around ``grasp-sim bench dataset`` (same flags): renders N 640x480 images
with each worker count into a temporary folder and prints images/s, with and without the
workers' start-up, and the time the ``--paper`` set (13,247 images) would take at that rate.
"""

import sys

from grasp_sim.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "dataset", *sys.argv[1:]]))
