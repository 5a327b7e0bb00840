# Seraji 1994 adaptive admittance (adaptive PID on the force error), tuned: the same integral
# gain as the tuned adaptive law (delta1 * w_p = 81 mm/(N s)); no derivative channel (w_d = 0,
# gamma1 = 0: without a sigma-leak the kd update gamma1 * q * e_dot only grows and destabilised
# every run); no ungated proportional terms (delta2 = alpha2 = gamma2 = 0, they push the finger
# towards the surface during the free approach).
# Its gains live in one place, the `seraji:` section of config/impedance_controller.yaml
# (the node defaults every scenario starts from); this variant only selects the law.
description: Seraji 1994 adaptive admittance, delta1 = 300, w_p = 0.27, alpha1 = 0.1, w_d = 0
impedance_controller:
  controller: seraji
