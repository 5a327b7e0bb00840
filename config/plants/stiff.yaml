# Plant preset `stiff` (docs/model.md "Stiffness presets"): the finger the paper's Fig. 17 implies.
# Ø1.5 mm 7x19 stainless wire rope (EA ~ 107 kN on its metallic section) from lead screws in
# the palm, 40 mm free length: k = EA / L = 2.7e6 N/m per tendon; fingertip ~51 kN/m along n,
# i.e. the force loop sees ~84 % of the 10 kN/m surface. Pretension, capacity, damping and
# the physics step are designed with it (docs/model.md). Scenario values override these.
description: Ø1.5 mm steel tendons from the palm (k = 2.7e6 N/m), fingertip ~51 kN/m along n
documented_stiffness: 51000.0   # N/m along n at the contact pose, static push test (tests/test_plants.py); K_θ model: 51,613
hand_sim_node:
  tendons:
    stiffness: 2700000.0    # N/m: 107 kN / 0.040 m
    damping: 200.0          # N s/m: loss factor ~0.12 at the first free mode (~1.6e3 rad/s)
    pretension: 150.0       # N: 56 µm of stretch; covers the contact's -33 N and the step's kick
    max_tension: 800.0      # N: half the rope's ~1.7 kN breaking load
  physics:
    substeps: 8             # 0.125 ms: the stiffest free mode at ~0.2 rad per MuJoCo step
