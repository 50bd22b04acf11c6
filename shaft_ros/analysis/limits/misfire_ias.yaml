# Order limits that detect a misfire (one cylinder cut out) from the free-end signal alone, the industry's way:
# order 1 of the measuring gear's instantaneous angular speed (shaft/measuring_gear velocity, 60 teeth at the
# free end), on the ship preset from 63 to 105 rpm. A ROS 2 parameter file of the analysis node:
# `shaft-ros analyze --limits misfire_ias`. For the twist of the model's state, see misfire.yaml.
#
# Derivation (as for misfire.yaml): at 105, 84 and 63 rpm (rated, 80 % and 60 %, on the propeller law), healthy
# and each cylinder cut out in turn (cylinder_gas_scale 0), from rest; after 4.7 s (modes.settle_time), 4 s Hann
# windows every 0.5 s over 16 s, order amplitudes of the IAS as the monitor reads the topic. Order 1 [rad/s]:
#    rpm  healthy  cyl 1    cyl 2    cyl 3    cyl 4    cyl 5    cyl 6
#    105  9.23e-3  3.11e-2  4.22e-2  5.43e-2  5.88e-2  5.84e-2  5.76e-2
#     84  4.87e-3  1.55e-2  2.15e-2  2.79e-2  2.84e-2  2.78e-2  2.77e-2
#     63  2.33e-3  5.65e-3  8.51e-3  1.07e-2  1.20e-2  1.17e-2  1.11e-2
# (healthy: the highest window; a misfire: its lowest.) A limit fixed over speed cannot hold: the weakest misfire
# at 63 rpm (5.65e-3) is below the healthy level at 105 (9.23e-3). On the propeller law the gas torque a cut-out
# takes away goes with n^2 (load_law), and both the healthy and the misfiring order 1 fall with it, so the limit
# follows n^2: scaled to 105 rpm by (105 / n)^2, healthy is at most 9.23e-3 (105 rpm; 7.61e-3 at 84, 6.47e-3 at
# 63) and the weakest misfire 1.57e-2 (cylinder 1 at 63 rpm; 2.42e-2 at 84, 3.11e-2 at 105): 1.70 apart.
# WARN at 1.2e-2 rad/s at 105 rpm is their geometric middle (1.30 x the highest healthy level, 1 / 1.30 of the
# weakest misfire). ERROR at 1.2e-1 is twice the strongest single misfire (5.9e-2, cylinder 4 at 105 rpm).
# Cylinder 1 is the weakest at every speed. Blind spot, as for the twist: two cylinders 180 deg apart in the
# firing order (1 and 4, 5 and 2, 3 and 6) cancel each other's order 1. Which cylinder misfires is not named
# by this set (the phase of order 1 against the firing order would tell; not built yet).
# Window and updates as misfire.yaml: 4 s, two updates a second.
/**:
  ros__parameters:
    window_s: 4.0
    update_hz: 2.0
    order_limits: ["ias:1:1.2e-2:1.2e-1:2@105"]
