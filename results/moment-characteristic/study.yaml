# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: moment-characteristic
kind: moment_characteristic
description: |
  Moment characteristics (1), (2), (3), (5), (7) over alpha for k_s = 1, 2, 3; fitted a_nk, m_nk.
confirm_large_run: false
moment:
  k_s: [1.0, 2.0, 3.0]
  alpha_points: 181
