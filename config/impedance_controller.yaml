# Parameters of impedance_controller. `controller` selects the force law; each law has its
# own section (all declared, so gains of any law can be changed while running; a law from
# another package adds its own section, docs/plugins.md).
# This file is the single source of the tuned gains: the variants config/controllers/
# {adaptive,classical,jung,seraji}.yaml only select a law and so run these gains (their
# comments say how each law was tuned). The paper's printed gains are
# config/controllers/adaptive_paper.yaml (and the dataclass defaults of
# impedance_controller.adaptive.AdaptiveParams). Why each gain differs from the paper:
# docs/deviations.md "Controller tuning"; results: docs/results.md.
# control_dt is not set here: the scenario loader copies hand_sim_node's physics.control_dt.
impedance_controller:
  ros__parameters:
    controller: adaptive          # adaptive | classical | jung | seraji | a registered plugin
    desired_force: [-3.0, 6.0, 0.0]   # N, environment on fingertip, finger_base
    max_desired_force: 20.0       # N, bound on |Fd| (desired_force and /desired_wrench)
    trajectory:
      theta_final: [0.0, -0.17, -1.25]
      duration: 0.5
    adaptive:                     # Section 4.1 (lengths in mm, docs/deviations.md), alpha1 and omega_v tuned
      Md: [200.0, 200.0, 200.0]
      Bd: [3000.0, 3000.0, 3000.0]
      Kd: [100.0, 100.0, 100.0]
      alpha1: 300.0               # paper 0.1
      beta1: 0.1
      lambda1: 0.1
      sigma1: 0.09
      sigma2: 0.001
      sigma3: 0.09
      omega_p: 0.27
      omega_v: 0.0025             # paper 0.25
    classical:                    # Eq. 8 alone (paper: Md 200, Bd 3000, Kd 100)
      Md: [0.00012, 0.00012, 0.00012]
      Bd: [0.036, 0.036, 0.036]
      Kd: [1.0, 1.0, 1.0]
    jung:                         # Jung et al. 2004
      Md: [0.00001, 0.00001, 0.00001]
      Bd: [0.015, 0.015, 0.015]
      Kd: [0.0, 0.0, 0.0]
      eta: 0.02
    seraji:                       # Seraji 1994
      delta1: 300.0
      alpha1: 0.1
      gamma1: 0.0
      delta2: 0.0
      alpha2: 0.0
      gamma2: 0.0
      w_p: 0.27
      w_d: 0.0
