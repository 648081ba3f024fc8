"""The fused headless loops: plant, sensors, faults, estimator, law and actuator in one compiled loop.

A headless run hands every object's arrays to one of these kernels (`FUSED[grid.integrator]`) and gets the
trace rows, the field p(s,t) and the metric accumulator back. Each loop is built from exactly the kernels
the ROS nodes call one sample at a time (plant/fd_kernels.plant_advance or plant/exact.exact_advance,
control/laws.controller_update, plant/actuator.actuator_update, the fault and sensor kernels), so a headless
run and a lockstep ROS run of the same scenario give the same numbers bit for bit.

Timing (the same for both loops and for the nodes): at every control sample t_k = k Tc the sensors read
p(t_k), the controller computes gamma_k, the actuator applies tau_k = B(gamma_k), and tau_k is held over
[t_k, t_k + Tc) while the plant advances; a trace row at t_n shows the command in force from t_n.
No fastmath: results must not depend on inlining.
"""
from __future__ import annotations

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..control.estimator import estimator_update, log_estimate
from ..control.laws import L_NONE, S_GAMMA, controller_update
from ..fault_kernels import apply_sensor_faults
from ..faults import accept_thrust, apply_thruster_fault  # plain Python, compiled in here (riser_core.jitable)
from ..plant.actuator import actuator_update  # plain Python, compiled in here (riser_core.jitable)
from ..plant.exact import X_DT, X_DX, exact_disturbance, exact_period, exact_rows
from ..plant.fd_kernels import C_D_MEAN, C_DT, C_DX, DIST_BLOCK, advance_in_block, boundary_signals, dist_block
from ..plant.sensors import apply_sensors
from ..tables.layouts import LOGGED, N_TRACE_HEAD, STATE, TRACE

# ---- trace row (layouts.TRACE): the head columns, then the logged controller state ----
T_T, T_P_TIP, T_SLOPE, T_SHEAR3 = TRACE["t"], TRACE["p_tip"], TRACE["slope"], TRACE["shear3"]
T_TAU, T_GAMMA, T_D = TRACE["tau"], TRACE["gamma"], TRACE["d"]
LOGGED_SLOTS = np.array([STATE[name] for name in LOGGED], dtype=np.int64)  # a constant array to numba


@njit(cache=True)
def record_row(row, t, p, dx, tau, d, st):
    """Fill one trace row (layouts.TRACE) from the plant nodes p, the thrust, d(t) and the controller state."""
    y0, y1, y3 = boundary_signals(p, dx)
    row[T_T], row[T_P_TIP], row[T_SLOPE], row[T_SHEAR3] = t, y0, y1, y3
    row[T_TAU], row[T_GAMMA], row[T_D] = tau, st[S_GAMMA], d
    for j in range(LOGGED_SLOTS.shape[0]):
        row[N_TRACE_HEAD + j] = st[LOGGED_SLOTS[j]]


@njit(cache=True)
def record_field(field, k, p):
    """field[k, :] = p as a loop. A slice assignment from an array compiles numba's shape-mismatch error (its
    message formatted with str and unicode concatenation) into the kernel: 2-4.6 s of each fused loop's compile
    (measured) and a larger cache entry for every process to load. Each row has the length of p
    (runs/simulation.run allocates (rows, N + 1))."""
    row = field[k]
    if row.shape[0] != p.shape[0]:
        raise ValueError("record_field: the field row and the plant state differ in length")
    for i in range(p.shape[0]):
        row[i] = p[i]


@njit(cache=True, inline="always")
def control_sample(ctrl, act, fa, sa, hold, p, dx, kc, Tc):
    """Control sample kc, the same in both fused loops: boundary signals -> sensor models (plant/sensors.py)
    -> sensor faults -> estimator (fed the thrust held over the last period) -> law -> actuator -> thruster
    fault -> the plant's input guard; hold = [tau in force, gamma]."""
    y0, y1, y3 = boundary_signals(p, dx)
    y0, y1, y3 = apply_sensors(sa, kc, y0, y1, y3)
    y0, y1, y3 = apply_sensor_faults(fa, kc, y0, y1, y3)
    y0, y1, y3 = estimator_update(ctrl.est, ctrl.state, y0, y1, y3, hold[0])
    gamma = controller_update(ctrl.kind, ctrl.gains, ctrl.state, y0, y1, y3, Tc)
    tau = apply_thruster_fault(fa, kc, actuator_update(act.params, act.state, gamma, Tc))
    hold[0] = accept_thrust(hold[0], tau)
    hold[1] = gamma


@njit(cache=True)
def simulate_fd(pa, ctrl, act, fa, sa, hold, n_ctrl, n_out, n0, n1, trace, field, track):
    """Fused loop of the FD plant over steps n0..n1-1: control every n_ctrl steps, a trace row every n_out steps.

    pa: fd_kernels.PlantArrays, ctrl: ControllerArrays, act: ActuatorArrays, fa: faults.FaultArrays (sensor
    faults on what the controller reads, thruster faults on what the actuator delivers), sa:
    sensors.SensorArrays (applied before the faults). hold[0] = tau, hold[1] = gamma currently held
    (zero-order hold), updated in place; a non-finite thrust is rejected (the previous one stays held).
    At each step: control (if due), record (if due), then advance the plant to the next event. The ROS
    nodes execute the same sequence one sample at a time through laws.controller_update,
    actuator.actuator_update and fd_kernels.plant_advance.
    """
    dp, p, coef, dtable = pa.dp, pa.p, pa.coef, pa.dtable
    dt = coef[C_DT]
    dx = coef[C_DX]
    Tc = n_ctrl * dt
    n = n0
    next_ctrl = -(-n0 // n_ctrl) * n_ctrl  # first multiple of n_ctrl at or after n0
    next_out = -(-n0 // n_out) * n_out
    offset = dist_block(dtable, n, dt, coef[C_D_MEAN], pa.d_amp, pa.d_om, pa.d_ph)
    while n < n1:
        if n >= offset + DIST_BLOCK:
            offset = dist_block(dtable, n, dt, coef[C_D_MEAN], pa.d_amp, pa.d_om, pa.d_ph)
        if n == next_ctrl:
            control_sample(ctrl, act, fa, sa, hold, p, dx, n // n_ctrl, Tc)
            # with no control (and no fault) the command is identically zero: one sample sets the hold for the run
            next_ctrl = next_ctrl + n_ctrl if ctrl.kind != L_NONE or fa.table.shape[0] or sa.on[0] else n1
        if n == next_out:
            record_row(trace[n // n_out], n * dt, p, dx, hold[0], dtable[n - offset], ctrl.state)
            record_field(field, n // n_out, p)
            log_estimate(ctrl.est, n // n_out)
            next_out += n_out
        nxt = min(next_ctrl, next_out, n1, offset + DIST_BLOCK)
        advance_in_block(dp, p, coef, pa.f_shape, dtable, offset, hold[0], hold[1], n, nxt, track)
        n = nxt


@njit(cache=True)
def simulate_exact(ea, ctrl, act, fa, sa, hold, n_ctrl, n_out, n0, n1, trace, field, track):
    """simulate_fd for the exact plant: control every n_ctrl steps, a trace row every n_out steps (a multiple
    of n_ctrl), one transition per control period (exact.exact_period, the body of exact_advance). Same
    arguments (ea: exact.ExactArrays), the same control sample, rows and field."""
    dt = ea.scal[X_DT]
    dx = ea.scal[X_DX]
    Tc = n_ctrl * dt
    p = ea.p
    n = n0
    while n < n1:
        control_sample(ctrl, act, fa, sa, hold, p, dx, n // n_ctrl, Tc)
        if n % n_out == 0:
            exact_rows(ea, 1, p.shape[0])
            record_row(trace[n // n_out], n * dt, p, dx, hold[0], exact_disturbance(ea, n * dt), ctrl.state)
            record_field(field, n // n_out, p)
            log_estimate(ctrl.est, n // n_out)
        nsteps = min(n_ctrl, n1 - n)
        exact_period(ea, hold[0], hold[1], n, nsteps, track)
        n += nsteps


FUSED = {"fd": simulate_fd, "exact": simulate_exact}  # grid.integrator -> its fused loop
