"""Experiment throughput with 1 and 2 workers (target: >= 1.8x on two cores).

Same as ``grasp-sim bench experiment``; run ``python bench/bench_experiment.py --help``.
Reports trials/s end to end (pool start-up and imports included) and in steady state
(from each worker's first finished trial to the last).
"""

import sys

from grasp_sim.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "experiment", *sys.argv[1:]]))
