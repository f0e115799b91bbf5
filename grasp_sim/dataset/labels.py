"""What a dataset's labels are: drawn by hand (the grasp-region masks) or grasped in
simulation (sparse outcomes of the episode's grasp from sampled pixels), or both.

A physical label is the outcome of the episode's grasp (its protocol, success criterion and
hand, :mod:`grasp_sim.control`) made from a candidate pixel's true surface point in the
image's own settled scene; the labels of an image are stored beside it in
``labels/NNNNN.json`` (:mod:`grasp_sim.dataset.physical`).
"""

from __future__ import annotations

from dataclasses import dataclass

from grasp_sim.exceptions import GraspSimError, UnknownNameError

LABEL_KINDS = ("human", "physical", "both")
HAND = "wam/bh8-282"  # the only hand the episode grasps with (grasp_sim.world.hand)
DEFAULT_CANDIDATES = 30  # candidate pixels an image
DEFAULT_OFF_OBJECT_SHARE = 0.2  # of them, drawn just off the silhouette
DEFAULT_BACKGROUND_SHARE = 0.0  # of them, drawn from the workspace away from the object
OFF_OBJECT_BAND_PX = 12  # [px at 640 wide] how far off the silhouette those lie


@dataclass(frozen=True)
class LabelSpec:
    """How a dataset's images are labelled.

    Attributes:
        kind: ``human`` (grasp-region masks only), ``physical`` (simulated grasp outcomes
            of sampled pixels) or ``both``.
        candidates: Candidate pixels an image (physical kinds).
        off_object_share: Share of the candidates drawn within ``OFF_OBJECT_BAND_PX`` of the
            silhouette, off the object (the rest uniformly on it).
        background_share: Share drawn from the rest of the workspace the episode looks for
            grasp points in (its ROI, ``episode.picking.workspace_roi``: table around the
            object), farther off the silhouette than the band. Grasped like the others:
            they teach a map of outcomes what its picks away from the object come to,
            which on- and near-object candidates never show it.
        protocol: The grasp protocol's name (``grasp_sim.control.PROTOCOLS``).
        criterion: The success criterion's name (``grasp_sim.control.CRITERIA``).
        hand: The hand that grasps.
        arm_dynamics: The arm's servo preset (``grasp_sim.world.robot.ARM_DYNAMICS``).
        settle_s: Physics time the object settles before the image and the grasps [s].
        snap_px: A candidate's true point is the nearest surface within this radius, as for
            a classifier's pick in an episode [px].
    """

    kind: str = "human"
    candidates: int = DEFAULT_CANDIDATES
    off_object_share: float = DEFAULT_OFF_OBJECT_SHARE
    protocol: str = "paper"
    criterion: str = "held"
    hand: str = HAND
    arm_dynamics: str = "barrett"
    settle_s: float = 0.3
    snap_px: int = 6
    background_share: float = DEFAULT_BACKGROUND_SHARE

    @property
    def physical(self) -> bool:
        """Whether the images get simulated grasp outcomes."""
        return self.kind in ("physical", "both")

    @property
    def human(self) -> bool:
        """Whether the grasp-region masks are labels."""
        return self.kind in ("human", "both")

    def identity(self) -> dict:
        """The header's ``labels`` field: what two runs must share to be one dataset."""
        if not self.physical:
            return {"kind": self.kind}
        # Named only when used: a set made before background candidates keeps its identity.
        background = {"background_share": self.background_share} if self.background_share else {}
        return {
            **background,
            "kind": self.kind,
            "candidates": self.candidates,
            "off_object_share": self.off_object_share,
            "protocol": self.protocol,
            "criterion": self.criterion,
            "hand": self.hand,
            "arm_dynamics": self.arm_dynamics,
            "settle_s": self.settle_s,
            "snap_px": self.snap_px,
        }


HUMAN = LabelSpec()


def label_spec(
    kind: str = "human",
    *,
    candidates: int = DEFAULT_CANDIDATES,
    off_object_share: float = DEFAULT_OFF_OBJECT_SHARE,
    background_share: float = DEFAULT_BACKGROUND_SHARE,
    protocol: str = "paper",
    criterion: str = "held",
) -> LabelSpec:
    """Checks label arguments and returns their spec (defaults: the episode's settings).

    Raises:
        UnknownNameError: An unknown label kind, protocol or criterion.
        GraspSimError: Zero or negative candidates, a share outside [0, 1), or shares that
            leave no candidate on the object.
    """
    from grasp_sim.control.protocols import get_criterion, get_protocol
    from grasp_sim.episode.settings import EpisodeSettings

    if kind not in LABEL_KINDS:
        raise UnknownNameError("label kind", kind, LABEL_KINDS)
    if kind == "human":
        return HUMAN
    get_protocol(protocol)  # the hand has only these protocols: the error lists them
    get_criterion(criterion)
    if int(candidates) < 1:
        raise GraspSimError(f"--candidates must be at least 1, got {candidates}")
    if not 0.0 <= off_object_share < 1.0:
        raise GraspSimError(f"--off-object-share must be in [0, 1), got {off_object_share}")
    if not 0.0 <= background_share < 1.0:
        raise GraspSimError(f"--background-share must be in [0, 1), got {background_share}")
    n = int(candidates)
    if n - round(off_object_share * n) - round(background_share * n) < 1:
        raise GraspSimError(
            f"--off-object-share {off_object_share} and --background-share {background_share}"
            f" leave none of {n} candidates on the object"
        )
    episode = EpisodeSettings()
    return LabelSpec(
        kind, int(candidates), float(off_object_share), protocol, criterion,
        HAND, episode.arm_dynamics, episode.settle_s, episode.snap_px, float(background_share),
    )  # fmt: skip
