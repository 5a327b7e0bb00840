# Parameters of tendon_controller (Eq. 18 with limits).
tendon_controller:
  ros__parameters:
    travel_limit: 0.025           # m, spool travel either side of the pretension position
    rate_limit: 0.1               # m/s
    kp: 0.0
    ki: 0.0
