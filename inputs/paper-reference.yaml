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
