"""Fall detection: the floor below the beam, the body itself, height and tilt; a standing robot
has not fallen."""

import mujoco

from df_common.rotations import rpy_to_quat, xyzw_to_wxyz
from df_sim.params import SimParameters
from df_sim.simulation import Go2Simulation


def _drop_at(sim, x, y, z, rpy=(0.0, 0.0, 0.0), ticks=400):
    sim.data.qpos[0:3] = (x, y, z)
    sim.data.qpos[3:7] = xyzw_to_wxyz(rpy_to_quat(rpy))
    sim.data.qvel[:] = 0.0
    for _ in range(ticks):
        sim.step_control()
        if sim.fall_status().fallen:
            break
    return sim.fall_status()


def test_a_robot_dropped_beside_the_beam_falls_on_the_floor(beam_map):
    sim = Go2Simulation(beam_map, SimParameters(hold_until_first_command=False))
    status = _drop_at(sim, 1.5, 0.4, 0.45)
    assert status.fallen
    assert status.reason.startswith("floor contact: ")
    assert 0.0 < status.time < 0.5


def test_standing_is_not_a_fall(beam_map, run_stand):
    sim = Go2Simulation(beam_map, SimParameters())
    run_stand(sim, 1000)
    assert not sim.fall_status().fallen and sim.fall_status().reason == ""


def test_the_body_touching_the_platform_is_a_fall(beam_map):
    sim = Go2Simulation(beam_map, SimParameters(hold_until_first_command=False, fall_min_base_height=0.01))
    status = _drop_at(sim, -0.6, 0.0, 0.3 + 0.2)      # no motor torque: the legs fold, the belly lands
    assert status.fallen and status.reason == "body contact: base with start_platform"


def test_roll_beyond_the_limit_is_a_fall_and_the_fall_is_latched_until_reset(beam_map, run_stand):
    sim = Go2Simulation(beam_map, SimParameters(hold_until_first_command=False))
    status = _drop_at(sim, -0.6, 0.0, 0.7, rpy=(0.8, 0.0, 0.0), ticks=1)
    assert status.fallen and status.reason.startswith("roll 0.8")
    first = (status.reason, status.time)
    run_stand(sim, 100)
    assert (sim.fall_status().reason, sim.fall_status().time) == first
    sim.reset()
    assert not sim.fall_status().fallen


def test_a_calf_against_the_beam_side_is_not_a_fall(beam_map):
    """The right legs hang down the beam's left side face, their calves pressed into it; the body is
    clear above: contacts with the beam, but no fall."""
    sim = Go2Simulation(beam_map, SimParameters())
    m, d, sc = sim.model, sim.data, sim.scene
    beam = next(b for b in beam_map.boxes if b.kind == "beam")
    d.qpos[0:3] = (1.5, 0.3, beam.top + 0.15)
    mujoco.mj_kinematics(m, d)
    right_feet_y = d.xpos[sc.foot_bodies[[1, 3]], 1].mean()
    d.qpos[1] += beam.y_max + 0.01 - right_feet_y        # right feet 1 cm inside the side face
    mujoco.mj_forward(m, d)
    touching = {m.body(m.geom_bodyid[g]).name for c in range(d.ncon) for g in d.contact.geom[c]
                if "beam" in {m.geom(h).name for h in d.contact.geom[c]} and m.geom_bodyid[g] != 0}
    assert {"FR_calf", "RR_calf"} <= touching
    assert sim._falls.cause(d, d.qpos[0:3], [0.0, 0.0, 0.0, 1.0]) is None
