# The paper's adaptive impedance controller with the gains printed in Section 4.1
# (lengths in mm, docs/deviations.md "Controller" 1). Too slow on this finger: see
# docs/deviations.md "Controller tuning" and docs/results.md.
description: adaptive impedance (Eqs. 7-11), the paper's printed gains
impedance_controller:
  controller: adaptive
  adaptive:
    Md: [200.0, 200.0, 200.0]
    Bd: [3000.0, 3000.0, 3000.0]
    Kd: [100.0, 100.0, 100.0]
    alpha1: 0.1
    beta1: 0.1
    lambda1: 0.1
    sigma1: 0.09
    sigma2: 0.001
    sigma3: 0.09
    omega_p: 0.27
    omega_v: 0.25
