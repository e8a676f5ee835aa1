# The one analysis of the pebble bed's flow regime (docs/pebble-bed.md,
# "The declared analysis"): the quasi-2D paper's question (Table 2, the
# line tests) asked of the scaled core (inputs/pebble-bed.yaml) at its two
# drain rates, with `silo-tools compare --pipeline inputs/pebble-pipeline.yaml`
# (tools/pebble-data.sh). The paper's pipeline (inputs/paper-pipeline.yaml,
# the reasons for each choice there) on the core's own window and log,
# fixed before any stationary drain ran.
name: pebble bed (declared pipeline, scaled core)

# After one turnover at the slower of the two rates (40,000 pebbles at
# 500 a second: 80 s; two at 1000 a second), so that the start-up is gone
# at both, to the input's end; one window for both rates.
from: 80
to: 200

# The core's log is written every 10 ms (output.log_interval).
sampling: points
interval: 0.01

difference: central

# Band from six periods in the window (0.05 Hz over 120 s) to 9 Hz;
# the removals come at 1000 (and 500) a second, far above it.
fmax: 9
tapers: 5
false_alarm: 0.01

subwindows: 4
block: 5
replicates: 400

agree_within: 2
paper_spread: 1

power_phases: 10
power_level: 0.9
