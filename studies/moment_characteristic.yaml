# Moment characteristic of the box in free-molecular flow (docs/models.md#torques; paper eqs. (1)-(7)).
#
# For the 1U, 2U and 3U box (k_s = l/b = 1, 2, 3): the spatial characteristic (1) at its two
# extremes in the spin angle (phi = 0 and 45 deg), its average over phi (2) and the sinusoidal
# fit (3), the mean part of the resonant decomposition (5) and its fit (7), all divided by
# |m0| = dx c0 S q / J_n, so the curves hold for any altitude and design. The fitted a_nk and
# m_nk are least-squares coefficients of sin(alpha) over [0, 180 deg], computed, not assumed.
# Nothing is assumed beyond the box in free-molecular flow with totally inelastic impact.
# Run:  aerostab run studies/moment_characteristic.yaml      (writes results/moment-characteristic/)
name: moment-characteristic
kind: moment_characteristic
description: >
  Moment characteristics (1), (2), (3), (5), (7) over alpha for k_s = 1, 2, 3; fitted a_nk, m_nk.
moment:
  k_s: [1, 2, 3]
  alpha_points: 181
