name: contact_80k
description: Force tracking on an 80,000 N/m cylinder, otherwise as contact_10k (Section 4.3, Fig. 15).
duration: 1.0
metrics: {kind: contact}
hand_sim_node:
  environment: {stiffness: 80000.0}
