"""Control laws: pure maths over floats and small numpy arrays, no I/O.

linearize      the seed 001 nonlinear models and central differences (sec. 4.2.2)
design/        gain design of seed 001 ch. IV: presets, models at any reference, LQR (given Q or
               pole assignment), Elkrief, Bar-Shalom, Batz-Kleinman, Gramian, dlqr, LQI; tables;
               seed000: seed 000's root-locus compensators and the sampled cascade check
scheduled      u = u_eq - K (x_hat - x_ref) (eq. 6.30) with the table entry nearest the
               reference, bumpless switches, integral action, attitude hold
gain_schedule  the entries the scheduled law can fly and the one a reference picks
gramian_plan   the open-loop transfer of a Gramian entry (eq. 4.43)
ismc           integral sliding-mode cascade of seed 000 (eq. 5.82-5.95), NED; with
               integral=False the plain SMC (eq. 5.63-5.75)
linear_cascade seed 000's PD, lead, PID, PID-opt cascades (sec. 5.1.4-5.1.6), standard or
               tracking, optional constant-disturbance observer
disturbance_observer  per-axis constant-disturbance observer (seed 000 sec. 5.1.4, [27])
siso           one axis of a linear compensator in floats (rate form), the sample clock
tilt           virtual acceleration -> desired roll, pitch, collective (eq. 5.76-5.78); Euler rates
allocation     "+" frame thrust/torques -> motor forces -> volts (eq. 3.44-3.46)
pwm            volts -> pulse width (eq. 6.62) with the PWM_* limits
common         ControlOutput, ErrorLimits, switching functions, IdleLaw

Every law has ``update(est, ref) -> ControlOutput``, ``reset()`` and ``armed``.
"""
