# Eq. 17 minimax quartic of the DIP coupling, theta4 = sum_i polycoef[i] theta3^i, written by
# finger_core.coupling_fit.coupling_fit_yaml() (a linear programme, scipy HiGHS). The simulator
# checks finger.xml's dip_coupling polycoef against it at start-up (no LP, no scipy);
# test_model.py re-derives it. Regenerate after any change of the coupling geometry.
coupling: {rho: 1.52, rp: 0.004, Lg: 0.027, rt: 0.0062, L3: 0.03, branch: -1}   # finger_core.geometry.CouplingParams
range: [-1.6, 0.0]   # theta3 (rad)
samples: 3201
polycoef: [-0.005919313116309222, 0.1432769871384323, -0.436299125700499, -0.15638852640898396, -0.020739356638077095]
max_error: 0.0002996499468581604   # rad over the samples
