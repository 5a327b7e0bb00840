# Parameters of impedance_controller. `controller` selects the force law; each law has its
# own section (all declared, so gains of any law can be changed while running).
impedance_controller:
  ros__parameters:
    controller: adaptive          # adaptive | classical | jung | seraji
    desired_force: [-3.0, 6.0, 0.0]   # N, environment on fingertip, finger_base
    trajectory:
      theta_final: [0.0, -0.17, -1.25]
      duration: 0.5
    adaptive:                     # Section 4.1 of the paper (lengths in mm, see docs/deviations.md)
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
