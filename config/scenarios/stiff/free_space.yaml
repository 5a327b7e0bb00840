# free_space on the stiff plant preset (docs/model.md "Stiffness presets"): the same experiment,
# the finger of config/plants/stiff.yaml, and the adaptive law's gains retuned for its
# ~8.4 kN/m loop (docs/results.md "Stiff preset"): alpha1 300 -> 30, beta1 0.1 -> 0.001,
# lambda1 0.1 -> 0.02 (the compliant tuning and the paper's gains diverge here).
name: free_space_stiff
description: Free-space joint tracking to [0, -0.17, -1.25] rad in 0.5 s (paper Section 4.2, Figs. 10-12); pure position control (Fd = 0). Stiff plant (config/plants/stiff.yaml).
duration: 0.8
metrics: {kind: free_space}
hand_sim_node:
  environment:
    placement:
      tip_at_contact: [0.3, 0.3, 0.0]   # cylinder moved far out of reach
impedance_controller:
  adaptive: {alpha1: 30.0, beta1: 0.001, lambda1: 0.02}
  # "In free space the finger motion is controlled by the position controller" (Section 4.2):
  # no force demand. With the contact Fd and no surface in reach, the adaptation gate's
  # at-rest rule would make every force law seek the missing surface after 0.5 s
  # (docs/deviations.md "Controller" 4).
  desired_force: [0.0, 0.0, 0.0]
plant: stiff
