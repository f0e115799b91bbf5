"""``python -m grasp_sim`` runs the command line."""

import sys

from grasp_sim.cli import main

sys.exit(main())
