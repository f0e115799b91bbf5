"""Training time per feature set: ``python bench/bench_train.py --data DIR [--fraction 0.2]``.

A thin wrapper around ``grasp-sim bench train`` (same flags): for each feature set, the time
to compute the training features, to fit, and to score the held-out images.
"""

import sys

from grasp_sim.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "train", *sys.argv[1:]]))
