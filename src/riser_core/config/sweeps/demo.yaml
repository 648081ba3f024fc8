# `make sweep-demo`: how robust is adaptive_inverse_hil on the HIL scenario (thruster.yaml: 2 MN, 1 MN/s thruster,
# 100 Hz) to what a rig gets wrong? Each quantity is varied alone (one at a time) around the scenario, 300 s each:
#   - model mismatch: the plant's true T, EI, m, d_a at 0.7-1.3 x the values the controller assumes (its nominal
#     vessel model adaptive_inverse_hil.*_nom stays at the paper's values);
#   - the true backlash B from 0 to twice the nominal 3e6 N (the controller does not know B: it adapts B_hat);
#   - the control period, 5 ms to 100 ms;
#   - the thruster: its thrust and rate limits together at 0.5-1.5 x (2 MN, 1 MN/s); the controller knows them.
# 25 cases; about 1-2 min on 2 cores. riser-sim sweep src/riser_core/config/sweeps/demo.yaml --out results/sweep_demo
duration: 300.0
controller: adaptive_inverse_hil
params: [thruster.yaml]
metrics: [rms_p_tip, settle_time, max_abs_gamma]
grid:
  mode: one_at_a_time
  axes:
    - {key: riser.T, scale: true, mismatch: true, values: [0.7, 0.85, 1.15, 1.3]}
    - {key: riser.EI, scale: true, mismatch: true, values: [0.7, 1.3]}
    - {key: riser.m, scale: true, mismatch: true, values: [0.7, 0.85, 1.15, 1.3]}
    - {key: riser.d_a, scale: true, mismatch: true, values: [0.7, 1.3]}
    - {key: backlash.B, values: [0.0, 1.5e+6, 4.5e+6, 6.0e+6]}
    - {key: control.period, values: [0.005, 0.02, 0.05, 0.1]}
    - {key: [thruster.tau_max, thruster.rate_max], name: thruster limits, scale: true, values: [0.5, 0.75, 1.25, 1.5]}
