# misfire_small: which cylinder misfires, and at which speed, on the ship preset (the dataset shipped in
# bags/datasets/misfire_small/). 3 speeds (rated 105 rpm, 80 % and 60 % of it) x 7 states (healthy, each
# cylinder misfiring: compression only, from 10 s on) = 21 runs of 20 s. 40 Hz keeps engine orders up to 11
# (20 Hz at 105 rpm) and the dataset, seven topics since the instruments', under 10 MB (50 Hz made 12 MB); the
# ship settles in 4.7 s, so 5-10 s is a healthy stretch of every run. The 60 % speed is held out of training,
# an operating condition a detector must generalise to; a fifth of the rest is validation. Features: the amplitudes of orders 0.5-6 in every channel over windows of
# 4 s (4 whole revolutions at 63 rpm: a 0.25-order resolution), for a detector that does not read bags.
name: misfire_small
preset: ship
sample_rate: 40
seed: 2026
scenario:
  duration: 20
  rpm: "{rpm}"
  events:
    - {at: 10, set: {cylinder_gas_scale: "{cylinder}"}}
factors:
  rpm: [105, 84, 63]
  cylinder:
    healthy: [1, 1, 1, 1, 1, 1]
    cyl1_out: [0, 1, 1, 1, 1, 1]
    cyl2_out: [1, 0, 1, 1, 1, 1]
    cyl3_out: [1, 1, 0, 1, 1, 1]
    cyl4_out: [1, 1, 1, 0, 1, 1]
    cyl5_out: [1, 1, 1, 1, 0, 1]
    cyl6_out: [1, 1, 1, 1, 1, 0]
design: {kind: grid}
splits:
  test: {rpm: [63]}
  validation: 0.2
features: {window_s: 4, orders: [0.5, 1, 1.5, 2, 3, 6]}
