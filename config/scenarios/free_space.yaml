name: free_space
description: Free-space joint tracking to [0, -0.17, -1.25] rad in 0.5 s (paper Section 4.2, Figs. 10-12).
duration: 0.8
metrics: {kind: free_space}
hand_sim_node:
  environment:
    placement:
      tip_at_contact: [0.3, 0.3, 0.0]   # cylinder moved far out of reach
