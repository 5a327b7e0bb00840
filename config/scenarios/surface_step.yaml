name: surface_step
description: The 10,000 N/m surface steps 0.5 mm toward the finger in 5 ms at 0.65 s (Section 4.4, Fig. 17).
duration: 1.0
metrics: {kind: step, t_step: 0.65}
hand_sim_node:
  environment:
    stiffness: 10000.0
    motion:
      kind: step
      step: {time: 0.65, distance: 0.0005, duration: 0.005}
