name: free_space
description: Free-space joint tracking to [0, -0.17, -1.25] rad in 0.5 s (paper Section 4.2, Figs. 10-12); pure position control (Fd = 0).
duration: 0.8
metrics: {kind: free_space}
hand_sim_node:
  environment:
    placement:
      tip_at_contact: [0.3, 0.3, 0.0]   # cylinder moved far out of reach
impedance_controller:
  # "In free space the finger motion is controlled by the position controller" (Section 4.2):
  # no force demand. With the contact Fd and no surface in reach, the adaptation gate's
  # at-rest rule would make every force law seek the missing surface after 0.5 s
  # (docs/deviations.md "Controller" 4).
  desired_force: [0.0, 0.0, 0.0]
