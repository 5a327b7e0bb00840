# contact_80k on the stiff plant preset (docs/model.md "Stiffness presets"): the same experiment,
# the finger of config/plants/stiff.yaml, and the adaptive law's gains retuned for its
# ~8.4 kN/m loop (docs/results.md "Stiff preset"): alpha1 300 -> 30, beta1 0.1 -> 0.001,
# lambda1 0.1 -> 0.02 (the compliant tuning and the paper's gains diverge here).
name: contact_80k_stiff
description: Force tracking on an 80,000 N/m cylinder, otherwise as contact_10k (Section 4.3, Fig. 15). Stiff plant (config/plants/stiff.yaml).
duration: 1.0
metrics: {kind: contact}
hand_sim_node:
  environment: {stiffness: 80000.0}

plant: stiff
impedance_controller:
  adaptive: {alpha1: 30.0, beta1: 0.001, lambda1: 0.02}
