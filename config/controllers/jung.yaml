# Jung, Hsia & Bonitz 2004 adaptive impedance (Kd = 0 on the force-tracked axes), tuned for
# the finger: quasi-static loop s^2 + (k_f/Bd) s + k_f eta/(Bd dt) = 0 with k_f ~ 1.6-1.9 N/mm
# gives zeta ~ 1.1 and poles at ~ -27 and -80 rad/s; the mass pole Bd/Md = 1,500 rad/s is
# above the loop.
# Its gains live in one place, the `jung:` section of config/impedance_controller.yaml
# (the node defaults every scenario starts from); this variant only selects the law.
description: Jung et al. 2004 adaptive impedance, Md = 1e-5, Bd = 0.015, eta = 0.02
impedance_controller:
  controller: jung
