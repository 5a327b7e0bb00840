# Parameters of hand_sim_node (ROS 2 params file). Every physics value and its default is
# documented in docs/model.md; any parameter of hand_sim_node/sim_config.py can be set here.
hand_sim_node:
  ros__parameters:
    mode: lockstep          # lockstep | realtime
    lockstep_delay: 1       # D: command for step k->k+1 comes from the state of step k-D+1
    duration: 0.0           # sim seconds, 0 = run until stopped
    expected_state_subscribers: 1
    model_file: ''          # MJCF scene; '' = the packaged models/scene.xml (docs/model.md, "Your own scene")
    physics:
      control_dt: 0.001     # s; the physics takes `substeps` MuJoCo steps per period
    tendons:
      stiffness: 100000.0   # N/m per tendon (1 mm braided Dyneema, 0.30 m: docs/model.md)
    environment:
      stiffness: 10000.0    # N/m (paper: 10,000 and 80,000)
      friction: 0.28
