# A small robustness sweep (riser-sim sweep --print-example): adaptive_inverse_hil on the HIL scenario
# (thruster.yaml: 2 MN, 1 MN/s thruster, 100 Hz), 14 cases of 30 s; about 15-30 s on 2 cores. Run it:
#   riser-sim sweep --print-example > example.yaml
#   riser-sim sweep example.yaml --out results/sweep_example            # every core; --workers N; --scheduler tcp://..
# Results: cases.csv / cases.jsonl (one row per case, appended as each finishes), summary.md, sweep.png.
# Re-running into the same --out skips the finished cases. Fields (all but duration and one block optional):
duration: 30.0                  # simulated seconds per case
controller: adaptive_inverse_hil  # as riser-sim run --controller
params: [thruster.yaml]         # parameter files (as --params; a bare name is an installed one; else relative to this file)
set: {output.rms_window: 10.0}  # overrides (as --set): the RMS of p(w,t) over the last 10 s
metrics: [rms_p_tip, settle_time, max_abs_tau]   # shown in summary.md and sweep.png (every metric is in the rows)
grid:                           # mode: product = every combination; one_at_a_time = each axis alone, others at base
  mode: one_at_a_time
  axes:
    - key: riser.T              # model mismatch: the plant's true tension is 0.7 / 1.3 x the value the controller
      scale: true               # assumes (adaptive_inverse_hil.T_nom stays 3e8); scale: the values are factors
      mismatch: true            # of the base value; mismatch: the controller keeps the base value of riser.T
      values: [0.7, 1.3]
    - key: backlash.B           # the true backlash, 0 to twice the nominal 3e6 N (absolute values)
      values: [0.0, 6.0e+6]
    - key: control.period       # the sample period [s] (base 0.01)
      values: [0.02, 0.05]
random:                         # n samples (seeded), each combined with every grid point: here 7 x 2 = 14 cases
  n: 2
  seed: 7
  axes:
    - key: [riser.EI, riser.m, riser.d_a]   # several keys moved together by one factor
      name: EI+m+d_a
      scale: true
      mismatch: true
      uniform: [0.7, 1.3]       # uniform on [lo, hi]; or choice: [a, b, ...]
