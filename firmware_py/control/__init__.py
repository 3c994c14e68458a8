"""Control laws: pure maths over floats and small numpy arrays, no I/O.

linearize      hover A, B of the seed 001 model by central differences (sec. 4.2.2)
lqr_design     Bryson-rule LQR (sec. 4.2.3), seed attitude design, default hover gains
state_feedback u = u_eq - K (x_hat - x_ref) (eq. 6.30) for any full12 gain entry
ismc           integral sliding-mode cascade of seed 000 (eq. 5.82-5.95), NED
allocation     "+" frame thrust/torques -> motor forces -> volts (eq. 3.44-3.46)
pwm            volts -> pulse width (eq. 6.62) with the PWM_* limits
common         ControlOutput, angle wrap, switching functions

Every law has ``update(est, ref) -> ControlOutput``, ``reset()`` and ``armed``.
"""
