"""Executing a grasp in MuJoCo: the WAM moves, the BarrettHand closes, the object is judged.

- ``grasp``: :class:`GraspExecutor` (plan, reach, approach, close, lift, hold, judge; the
  touch-guided tries from above for flat objects) and :func:`execute_grasp`, which builds one
  and runs it.
- ``grasp_settings``: :class:`GraspSettings` (timing, thresholds, tries) and
  :class:`GraspResult`.
- ``runner``: :class:`ArmRunner` steps the scene along joint paths, raising
  :class:`SimUnstable` on a MuJoCo warning, a NaN or a runaway speed.
- ``touch``: the object's lowest point and the hand turns and shifts of the tries from above.
- ``hand_drive``: :class:`HandDrive`, the hand's motors (speeds, the TorqueSwitch).
- ``kernels``: the compiled (numba) arithmetic of a control period, the hand drive's and
  the runner's speed watch (bit for bit the same code interpreted).
- ``protocols``: the named :class:`Protocol` (``paper``, ``touch_retry``) and
  :class:`Criterion` (``held``, ``lift_only``) presets.
- ``holding``: contacts from opposite sides and the perturbation of the ``held`` criterion.
- ``parallel_grasp``: :class:`ParallelGraspExecutor`, the same steps and verdict for a
  parallel gripper (the Panda's, a URDF robot's), with its :class:`GripperDrive`.
"""

from grasp_sim.control.grasp import GraspExecutor, execute_grasp
from grasp_sim.control.grasp_settings import (
    DEFAULT_GRASP,
    GraspProgress,
    GraspResult,
    GraspSettings,
)
from grasp_sim.control.hand_drive import DEFAULT_HAND_DRIVE, HandDrive, HandDriveSettings
from grasp_sim.control.holding import contact_normals, opposing, perturb
from grasp_sim.control.parallel_grasp import GripperDrive, ParallelGraspExecutor
from grasp_sim.control.protocols import (
    CRITERIA,
    HELD,
    LIFT_ONLY,
    PAPER,
    PROTOCOLS,
    TOUCH_RETRY,
    Criterion,
    Protocol,
    get_criterion,
    get_protocol,
)
from grasp_sim.control.runner import ArmRunner, SimUnstable
from grasp_sim.control.touch import lowest_z, top_tries

__all__ = [
    "CRITERIA",
    "DEFAULT_GRASP",
    "DEFAULT_HAND_DRIVE",
    "HELD",
    "LIFT_ONLY",
    "PAPER",
    "PROTOCOLS",
    "TOUCH_RETRY",
    "ArmRunner",
    "Criterion",
    "GraspExecutor",
    "GraspProgress",
    "GraspResult",
    "GraspSettings",
    "GripperDrive",
    "HandDrive",
    "HandDriveSettings",
    "ParallelGraspExecutor",
    "Protocol",
    "SimUnstable",
    "contact_normals",
    "execute_grasp",
    "get_criterion",
    "get_protocol",
    "lowest_z",
    "opposing",
    "perturb",
    "top_tries",
]
