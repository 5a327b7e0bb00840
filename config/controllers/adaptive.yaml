# The paper's adaptive impedance controller, tuned for this finger (the product default).
# Its gains live in one place, the `adaptive:` section of config/impedance_controller.yaml
# (the node defaults every scenario starts from); this variant only selects the law.
description: adaptive impedance (Eqs. 7-11), tuned (alpha1 = 300, omega_v = 0.0025)
impedance_controller:
  controller: adaptive
