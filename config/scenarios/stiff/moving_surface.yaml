# moving_surface on the stiff plant preset (docs/model.md "Stiffness presets"): the same experiment,
# the finger of config/plants/stiff.yaml, and the adaptive law's gains retuned for its
# ~8.4 kN/m loop (docs/results.md "Stiff preset"): alpha1 300 -> 30, beta1 0.1 -> 0.001,
# lambda1 0.1 -> 0.02 (the compliant tuning and the paper's gains diverge here).
name: moving_surface_stiff
description: The surface moves at 0.025 m/s along z with Coulomb friction; Fd = [-3, 6, -1.88] N (Section 4.4, Fig. 19). Stiff plant (config/plants/stiff.yaml).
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
  adaptive: {alpha1: 30.0, beta1: 0.001, lambda1: 0.02}
  desired_force: [-3.0, 6.0, -1.88]
plant: stiff
