# Classical impedance control (Eq. 8, Delta X = 0), tuned: target stiffness Kd = 1 N/mm
# (1,000 N/m, of the order of the finger's own 1.9 kN/m), Md and Bd for a critically damped
# contact response at ~150 rad/s with the finger in series (Kd + k_f ~ 2.7 N/mm).
# Its steady contact error is ~ |Fd| Kd / (Kd + k_f), its free-space offset |Fd| / Kd.
# Its gains live in one place, the `classical:` section of config/impedance_controller.yaml
# (the node defaults every scenario starts from); this variant only selects the law.
description: classical impedance (Eq. 8), Kd = 1 N/mm, Md = 1.2e-4, Bd = 0.036
impedance_controller:
  controller: classical
