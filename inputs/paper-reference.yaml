# The paper's published values (../shared/paper, "Numerical Analysis of
# Granular Flows in a Silo ..."), for `silo-tools compare --reference`:
# Table 2 (the correlations), section (3) and Figs. 5-6 (the fundamentals),
# section (4) (the regimes). They hold for the stationary part, t > 100 s.
# The labels are those `silo-tools compare` gives runs whose log states the
# rate (`# rate_per_min=...`). The paper states no error bars, no <F> level
# and no sampling interval (docs/reproduction.md).
source: "the paper's Table 2, Figs. 5-6 and section (4)"
from: 100
runs:
  - label: 600/min
    rho_df_v: 0.49
    rho_df_dv: -0.19
    force_fundamental: 0.122   # T* = 8.2 s
    speed_fundamental: none
    regime: kinetic
  - label: 1200/min
    rho_df_v: 0.40
    rho_df_dv: -0.13
  - label: 6000/min
    rho_df_v: 0.70
    rho_df_dv: -0.09
    force_fundamental: none    # "fluctuates intensely", no fundamental
    speed_fundamental: 3.333   # T* = 0.3 s
    regime: kinematic
# The paper's central claim, the contrast of its slow and fast flow
# (sections (2)-(4)): rho(dF/dt, V) 0.21 higher at 6000/min than at
# 600/min (0.70 against 0.49); a line of <F> at 600/min and none at
# 6000/min; a line of <V> at 6000/min and none at 600/min.
contrast:
  slow: 600/min
  fast: 6000/min
  rho_df_v_gap: 0.21
  force_line: 0.122
  speed_line: 3.333
