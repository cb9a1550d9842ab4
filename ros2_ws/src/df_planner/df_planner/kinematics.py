"""What the planner needs of the Go2 model, all read from the URDF/SRDF through Pinocchio: where
the hips and feet are at the SRDF standing pose, the standing height, the legs' reach, and forward
kinematics of a measured state.

Foot positions are the URDF foot frames, which are the centres of df_sim's foot spheres: a foot
standing on a surface at height h has its frame at h + foot_radius.
"""

from dataclasses import dataclass

import numpy as np

from df_common.conventions import FOOT_FRAMES, LEG_NAMES
from df_common.go2_model import load_pinocchio_model, standing_configuration


@dataclass(frozen=True)
class StandingGeometry:
    nominal_foot_offsets: np.ndarray  # (4, 2) body-frame xy of each nominal foothold w.r.t. the base
    standing_height: float            # base height above the surface the feet stand on [m]
    stance_centre_offset: np.ndarray  # (2,) body-frame xy of the feet's centroid w.r.t. the base
    leg_length: float                 # thigh + calf [m]
    hip_height: float                 # thigh joint above the foot centre at the standing pose [m]
    reach_radius: float               # horizontal distance a foothold may lie from its nominal [m]


class LegKinematics:
    """Pinocchio model and data, built once; `foot_positions(state)` per planning tick."""

    def __init__(self, model=None):
        import pinocchio as pin

        self._pin = pin
        self.model = model if model is not None else load_pinocchio_model()
        self.data = self.model.createData()
        self.foot_frame_ids = [self.model.getFrameId(name) for name in FOOT_FRAMES]
        self._q = np.zeros(self.model.nq)

    def foot_positions(self, position, quaternion_xyzw, joint_positions) -> np.ndarray:
        """(4, 3) world positions of the foot frames (sphere centres)."""
        pin = self._pin
        q = self._q
        q[0:3] = position
        quat = np.asarray(quaternion_xyzw, dtype=float)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:19] = joint_positions
        pin.forwardKinematics(self.model, self.data, q)
        out = np.empty((4, 3))
        for leg, fid in enumerate(self.foot_frame_ids):
            out[leg] = pin.updateFramePlacement(self.model, self.data, fid).translation
        return out

    def standing_geometry(self, foot_radius: float, reach_fraction: float) -> StandingGeometry:
        """Nominal footholds: x of each hip (abduction) joint, y of each foot, at the SRDF standing
        pose (the thigh joint's lateral placement plus the leg's lateral foot offset)."""
        pin = self._pin
        model, data = self.model, self.data
        q = standing_configuration(model)
        pin.framesForwardKinematics(model, data, q)
        base = q[0:3]
        feet = np.array([data.oMf[fid].translation for fid in self.foot_frame_ids])
        hips = np.array([data.oMi[model.getJointId(f"{leg}_hip_joint")].translation for leg in LEG_NAMES])
        thighs = np.array([data.oMi[model.getJointId(f"{leg}_thigh_joint")].translation for leg in LEG_NAMES])
        offsets = np.column_stack([hips[:, 0] - base[0], feet[:, 1] - base[1]])
        standing_height = float(base[2] - feet[:, 2].mean() + foot_radius)
        calf_id = model.getJointId("FL_calf_joint")
        thigh_len = float(np.linalg.norm(model.jointPlacements[calf_id].translation))
        calf_len = float(np.linalg.norm(model.frames[self.foot_frame_ids[0]].placement.translation))
        leg_length = thigh_len + calf_len
        hip_height = float((thighs[:, 2] - feet[:, 2]).mean())
        reach = float(np.sqrt(max((reach_fraction * leg_length) ** 2 - hip_height ** 2, 0.0)))
        centre = feet[:, :2].mean(axis=0) - base[:2]
        return StandingGeometry(offsets, standing_height, centre, leg_length, hip_height, reach)
