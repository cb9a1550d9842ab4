# Defaults of df_mpc (MpcNodeParameters and MpcParameters in df_mpc/parameters.py; the test
# test_config_yaml_mirrors_the_dataclass_defaults keeps the two equal). Where each number comes
# from: docs/mpc.md. Set use_sim_time at launch in simulation.
mpc_node:
  ros__parameters:
    # node
    rate_hz: 200.0              # solves per second of (sim) time, >= 100
    max_state_age: 0.02         # [s] newest robot state older than this: publish nothing
    max_plan_age: 0.1           # [s] plan t0 older than the state by more than this: publish nothing
    # MPC
    horizon: 15                 # N steps
    dt: 0.02                    # [s] step; the plan's dt must equal it
    state_weights: [0.25, 0.25, 10.0, 2.0, 20.0, 50.0, 0.01, 0.01, 0.3, 0.2, 2.0, 0.1]
                                # roll pitch yaw x y z wx wy wz vx vy vz
    force_weight: 1.0e-6        # per N^2
    mu: 0.6                     # friction pyramid
    f_min: 10.0                 # [N] normal force of a stance foot
    f_max: 200.0                # [N]
    max_solve_ms: 3.0           # OSQP time limit; over it the previous solution, shifted, is used
    osqp_eps_abs: 1.0e-4        # in the scaled QP (forces / m g)
    osqp_eps_rel: 1.0e-4
    osqp_max_iter: 4000
    osqp_check_termination: 5
    osqp_scaling: 3
    osqp_polishing: false
    accept_inaccurate: true
