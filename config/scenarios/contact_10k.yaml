name: contact_10k
description: Force tracking on a 10,000 N/m cylinder, Fd = [-3, 6, 0] N (Section 4.3, Fig. 14).
duration: 1.0
metrics: {kind: contact}
hand_sim_node:
  environment: {stiffness: 10000.0}
