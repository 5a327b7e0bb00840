# The paper's adaptive impedance controller, tuned for this finger (the product default:
# config/impedance_controller.yaml holds the same gains). Two changes to Section 4.1, both
# explained in docs/deviations.md "Controller tuning":
#   alpha1 0.1 -> 300   integral gain alpha1*omega_p = 81 mm/(N s): with the finger's
#                       1.6-1.9 N/mm along n the force loop closes at ~130-150 rad/s
#   omega_v 0.25 -> 0.0025   keeps alpha1*omega_v (a position feedback inside g) at 0.75 < 1
description: adaptive impedance (Eqs. 7-11), tuned (alpha1 = 300, omega_v = 0.0025)
impedance_controller:
  controller: adaptive
  adaptive:
    Md: [200.0, 200.0, 200.0]
    Bd: [3000.0, 3000.0, 3000.0]
    Kd: [100.0, 100.0, 100.0]
    alpha1: 300.0
    beta1: 0.1
    lambda1: 0.1
    sigma1: 0.09
    sigma2: 0.001
    sigma3: 0.09
    omega_p: 0.27
    omega_v: 0.0025
