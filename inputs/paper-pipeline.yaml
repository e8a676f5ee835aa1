# The one analysis behind every verdict of docs/reproduction.md against the
# paper (`silo-tools compare --pipeline inputs/paper-pipeline.yaml
# --reference inputs/paper-reference.yaml`). Every other sampling,
# difference or window is sensitivity (`silo-tools sensitivity`) and is
# labelled so. The reasons come from the paper's text and the physics, not
# from which choice agrees; docs/reproduction.md says what had been looked
# at before this file was written (docs/reproduction/history.md has it).
name: paper Table 2 and fundamentals (declared pipeline)

# The paper's stationary part: "the variables are almost steady in time
# when t > 100 s", to its T_s = 200 s.
from: 100
to: 200

# Point samples at the log's own 1 ms. Eqs. 4-5 define <F> and <V> as
# ensemble averages over the particles at one instant, and Eq. 6 correlates
# those series: a DEM code of the paper's kind evaluates the sums at a step
# and writes the instant's values, not time averages. Eq. 7,
# <dF/dt> ~ k <V> + eta <dV/dt>, is a relation between rates at one
# instant, so the derivative is taken over the shortest interval the data
# allow: 1 ms, the spec's log interval, about one collision time
# (1.06e-3 s) and a tenth of the removal period at 6000/min (0.01 s). The
# paper's "eta/k ~ 3e-5 << 1" argument holds at any interval well above
# 3e-5 s (eta <dV/dt> / k <V> ~ 3e-5 s / 1 ms = 0.03). The Nyquist frequency of
# 1 ms, 500 Hz, is far above the 3.333 Hz line and above every rate's
# removal frequency (10, 20, 100 Hz), so nothing folds into the band.
# It is also the pipeline of silo's first comparison with the paper,
# written down before any other sampling was tried.
sampling: points
interval: 0.001

# Central differences, paired with <V> at the centre: the spec's
# ("derivatives d<F>/dt and d<V>/dt (central differences)"), and Eq. 7
# pairs dF/dt and V at the same instant; a forward or backward difference
# pairs them half an interval apart.
difference: central

# The line test: sine multitaper, 5 tapers, 1 % global false alarm over the
# band. The band runs from six periods in the window (0.06 Hz, below the
# paper's 0.122 Hz) to 9 Hz: above 3.333 Hz and below the slowest rate's
# removal frequency (10 Hz at 600/min), so the schedule's own line is
# never a candidate.
fmax: 9
tapers: 5
false_alarm: 0.01

# Error bars: the larger of a moving-block bootstrap (blocks of 5 s,
# longer than the series' memory, 400 replicates) and the spread of four
# 25 s sub-windows.
subwindows: 4
block: 5
replicates: 400

# Agreement: within 2 combined standard errors, no exceptions. The paper's
# number is one realisation of the same chaotic flow, with a scatter of its
# own that it does not state; it is taken as silo's (paper_spread = 1), so
# the combined error is sqrt(2) times silo's.
agree_within: 2
paper_spread: 1

# Detection power of the line test: the smallest sine, as a share of the
# series' variance, that the test finds at a frequency in 9 of 10 phases
# when added to the run's own series.
power_phases: 10
power_level: 0.9
