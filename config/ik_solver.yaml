# Parameters of ik_solver (Eqs. 13-17).
ik_solver:
  ros__parameters:
    method: newton                # newton (fast path) | scipy (least squares, the paper's fsolve)
    theta1_limits: [-0.35, 0.35]
    theta2_limits: [-1.6, 0.3]
    theta3_limits: [-1.6, 0.0]
    tolerance: 1.0e-09
