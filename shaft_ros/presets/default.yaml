# The default set: the paper's numbers (paper.yaml) with the two changes that make it a model that runs.
base: paper

# 1. Coupling stiffness k_c = 0.2 * sqrt(k_t * k_l) per segment instead of the paper's 5.25e8 N.
#    The paper's value breaks static stability (k_c^2 < k_t k_l) in segments 1 and 6 and leaves
#    segments 2-5 at 94 % of the limit, where the potential is almost singular. A fixed fraction of
#    each segment's limit keeps every segment equally far from it; at 0.2 the largest longitudinal
#    components at 105 and 130 rpm fall at the orders the paper reports (6, 13 and 5, 10; see
#    model-notes), while a stronger coupling shifts weight to the forcing orders 2-4.
k_c: [2.0807e7, 1.0835e8, 1.0835e8, 1.0835e8, 1.0835e8, 8.4710e7]

# 2. Material damping, which the paper mentions ("diagonal, material") but does not quantify:
#    2 % of critical for every segment, a usual value for steel shafting with its couplings.
damping_ratio_torsional: 0.02
damping_ratio_axial: 0.02
