"""A joint-PD stand with a static feed-forward, for tests and the benchmark (the stack's own
driver is df_driver): every motor tracks the SRDF standing pose, plus the torques that hold the
robot's weight on its four feet in that pose, computed once with Pinocchio from the URDF."""

import numpy as np

from df_common import go2_model
from df_common.conventions import FOOT_FRAMES
from df_common.types import MODE_STAND, LegCommand, RobotState


def standing_feedforward(model=None):
    """(standing joint angles, joint torques) of static equilibrium in the SRDF standing pose with
    all four feet loaded: g(q) = S^T tau + J^T f, with the minimum-norm foot forces f that carry
    the base's share of g and tau the rest."""
    import pinocchio as pin

    model = model if model is not None else go2_model.load_pinocchio_model()
    data = model.createData()
    q = go2_model.standing_configuration(model)
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = np.vstack([pin.getFrameJacobian(model, data, model.getFrameId(f),
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3] for f in FOOT_FRAMES])
    f = np.linalg.lstsq(J[:, :6].T, g[:6], rcond=None)[0]
    tau = g[6:] - J[:, 6:].T @ f
    return q[7:].copy(), tau


class StandController:
    def __init__(self, kp: float = 60.0, kd: float = 3.0, model=None):
        if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
            raise ValueError(f"kp and kd must be finite and >= 0, got {kp}, {kd}")
        self.kp, self.kd = float(kp), float(kd)
        self.q_stand, self.tau_ff = standing_feedforward(model)

    def command(self, state: RobotState) -> LegCommand:
        n = self.q_stand.size
        return LegCommand(t=state.t, position=self.q_stand.copy(), velocity=np.zeros(n),
                          kp=np.full(n, self.kp), kd=np.full(n, self.kd), torque=self.tau_ff.copy(),
                          mode=MODE_STAND)
