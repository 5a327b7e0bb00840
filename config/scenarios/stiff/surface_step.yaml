# surface_step on the stiff plant preset (docs/model.md "Stiffness presets"): the same experiment,
# the finger of config/plants/stiff.yaml, and the adaptive law's gains retuned for its
# ~8.4 kN/m loop (docs/results.md "Stiff preset"): alpha1 300 -> 30, beta1 0.1 -> 0.001,
# lambda1 0.1 -> 0.02 (the compliant tuning and the paper's gains diverge here).
name: surface_step_stiff
description: The 10,000 N/m surface steps 0.5 mm toward the finger in 5 ms at 0.65 s (Section 4.4, Fig. 17). Stiff plant (config/plants/stiff.yaml).
duration: 1.0
metrics: {kind: step, t_step: 0.65}
hand_sim_node:
  environment:
    stiffness: 10000.0
    motion:
      kind: step
      step: {time: 0.65, distance: 0.0005, duration: 0.005}

plant: stiff
impedance_controller:
  adaptive: {alpha1: 30.0, beta1: 0.001, lambda1: 0.02}
