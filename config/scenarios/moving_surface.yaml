name: moving_surface
description: The surface moves at 0.025 m/s along z with Coulomb friction; Fd = [-3, 6, -1.88] N (Section 4.4, Fig. 19).
duration: 1.0
metrics: {kind: moving}
hand_sim_node:
  environment:
    stiffness: 10000.0
    friction: 0.28
    motion:
      kind: velocity
      velocity: {velocity: -0.025, start_time: 0.5}
impedance_controller:
  desired_force: [-3.0, 6.0, -1.88]
