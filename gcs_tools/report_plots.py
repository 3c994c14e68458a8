"""The PNG plots of a recorded flight: track vs reference on the map and in 3-D, position and
attitude errors, motor PWM and voltages, battery, estimator vs truth, mode timeline.

A plot whose messages are not in the log is skipped with a note (``Figures.skipped``), never an
error. matplotlib is imported only when plotting (it is an optional dependency).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .flightlog import FlightLog
from .report_metrics import Segments, attitude_references, wrap_pi_array

__all__ = ["Figures", "plot_all"]


@dataclass
class Figures:
    written: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def _plt():
    try:
        import matplotlib
    except ImportError as exc:
        raise RuntimeError("matplotlib is needed for the plots (pip install matplotlib, or .[plot])") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path: Path, figs: Figures) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    figs.written.append(path)


def _shade_segments(ax, seg: Segments | None) -> None:
    if seg is not None and seg.takeoff is not None:
        ax.axvspan(*seg.takeoff, color="tab:green", alpha=0.08, lw=0)


def _label_row(a, b, name: str, unit: str, seg: Segments | None) -> None:
    """One row of an output / error grid: its labels, the take-off shading and the grid."""
    a.set_ylabel(f"{name} [{unit}]")
    b.set_ylabel(f"{name} error [{unit}]")
    for x in (a, b):
        _shade_segments(x, seg)
        x.grid(True, alpha=0.3)


def _finish_error_grid(plt, fig, axes, error_title: str, path: Path, figs: Figures) -> None:
    """Legend, the error column's title, the time axes, then save."""
    axes[0][0].legend(fontsize=8)
    axes[0][1].set_title(error_title)
    axes[-1][0].set_xlabel("vehicle time [s]")
    axes[-1][1].set_xlabel("vehicle time [s]")
    _save(plt, fig, path, figs)


def plot_all(log: FlightLog, out_dir: Path, seg: Segments | None) -> Figures:
    plt = _plt()
    figs = Figures()
    est, ref, truth = log.estimate_position(), log.reference(), log.truth()
    att, motors, packs = log.estimate_attitude(), log.motors(), log.batteries()

    # -- track vs reference, map and 3-D
    if est is None and truth is None:
        figs.skipped.append("track: no LOCAL_POSITION_NED or HIL_STATE_QUATERNION in the log")
    else:
        fig, ax = plt.subplots(figsize=(6, 6))
        for s, label, color in ((ref, "reference", "k"), (est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
            if s is not None:
                ax.plot(s["e_m"], s["n_m"], color=color, ls="--" if label == "reference" else "-", label=label, lw=1)
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_title("track (map)")
        ax.axis("equal")
        ax.grid(True, alpha=0.3)
        ax.legend()
        _save(plt, fig, out_dir / "track_map.png", figs)

        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
        for s, label, color in ((ref, "reference", "k"), (est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
            if s is not None:
                ax.plot(s["e_m"], s["n_m"], -s["d_m"], color=color, label=label, lw=1,
                        ls="--" if label == "reference" else "-")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_zlabel("height [m]")
        ax.set_title("track (3-D)")
        ax.legend()
        _save(plt, fig, out_dir / "track_3d.png", figs)

    # -- position vs reference, and error
    pos = truth if truth is not None else est
    if pos is None or ref is None:
        figs.skipped.append("position errors: " + ("no POSITION_TARGET_LOCAL_NED (reference) in the log"
                                                   if ref is None else "no position in the log"))
    else:
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
        for k, (col, name, sign) in enumerate((("n_m", "north", 1), ("e_m", "east", 1), ("d_m", "height", -1))):
            a, b = axes[k]
            a.plot(ref.time_s, sign * ref[col], "k--", lw=1, label="reference")
            for s, label, color in ((est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
                if s is not None:
                    a.plot(s.time_s, sign * s[col], color=color, lw=1, label=label)
                    b.plot(s.time_s, sign * (ref.at(s.time_s, col) - s[col]), color=color, lw=1, label=label)
            _label_row(a, b, name, "m", seg)
        _finish_error_grid(plt, fig, axes, "reference - output", out_dir / "position_error.png", figs)

    # -- attitude and its error against (phi_r, theta_r, yaw_r)
    attitude = truth if truth is not None else att
    target = log.attitude_target()
    if attitude is None:
        figs.skipped.append("attitude: no ATTITUDE or HIL_STATE_QUATERNION in the log")
    else:
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
        for k, (col, name) in enumerate((("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw"))):
            a, b = axes[k]
            if col == "yaw_rad" and ref is not None:
                a.plot(ref.time_s, np.degrees(ref["yaw_rad"]), "k--", lw=1, label="reference")
            for s, label, color in ((att, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
                if s is None:
                    continue
                a.plot(s.time_s, np.degrees(s[col]), color=color, lw=1, label=label)
                if col != "yaw_rad":
                    r = attitude_references(target, s.time_s)[0 if col == "roll_rad" else 1]
                elif ref is not None:
                    r = ref.at(s.time_s, "yaw_rad")
                else:
                    continue                              # no yaw reference in the log
                b.plot(s.time_s, np.degrees(wrap_pi_array(r - s[col])), color=color, lw=1, label=label)
            _label_row(a, b, name, "deg", seg)
        _finish_error_grid(plt, fig, axes, "reference - output" + ("" if target is not None else " (phi_r = theta_r = 0)"),
                           out_dir / "attitude_error.png", figs)

    # -- motors
    if motors is None:
        figs.skipped.append("motors: no SERVO_OUTPUT_RAW in the log")
    else:
        fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        for i in range(1, 5):
            a.plot(motors.time_s, motors[f"pwm{i}_us"], lw=1, label=f"motor {i}")
            b.plot(motors.time_s, motors[f"voltage{i}_v"], lw=1, label=f"motor {i}")
        a.set_ylabel("PWM [us]")
        b.set_ylabel("ESC voltage u_i [V]")
        b.set_xlabel("vehicle time [s]")
        a.set_title("motor outputs (V = (pwm - 750)/250, Velosa 2011 eq. 6.62)")
        a.legend(fontsize=8, ncol=4)
        for x in (a, b):
            x.grid(True, alpha=0.3)
        _save(plt, fig, out_dir / "motors.png", figs)

    # -- battery
    if not packs:
        figs.skipped.append("battery: no BATTERY_STATUS in the log")
    else:
        fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        for pack, s in packs.items():
            axes[0].plot(s.time_s, s["voltage_v"], marker=".", lw=1, label=f"pack {pack}")
            axes[1].plot(s.time_s, s["current_a"], marker=".", lw=1)
            axes[2].plot(s.time_s, 100 * s["remaining"], marker=".", lw=1)
        for x, label in zip(axes, ("voltage [V]", "current [A]", "remaining [%]")):
            x.set_ylabel(label)
            x.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        axes[0].set_title("battery (BATTERY_STATUS)")
        axes[-1].set_xlabel("vehicle time [s]")
        _save(plt, fig, out_dir / "battery.png", figs)

    # -- estimator vs truth
    if truth is None or (est is None and att is None):
        figs.skipped.append("estimator vs truth: no HIL_STATE_QUATERNION in the log (enable it with "
                            "MAV_CMD_SET_MESSAGE_INTERVAL 511, param1 115)" if truth is None
                            else "estimator vs truth: no estimate in the log")
    else:
        fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        if est is not None:
            for col, name in (("n_m", "north"), ("e_m", "east"), ("d_m", "down")):
                a.plot(est.time_s, est[col] - truth.at(est.time_s, col), lw=1, label=name)
            a.set_ylabel("estimate - truth [m]")
            a.legend(fontsize=8)
        if att is not None:
            for col, name in (("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw")):
                b.plot(att.time_s, np.degrees(wrap_pi_array(att[col] - truth.at(att.time_s, col))), lw=1, label=name)
            b.set_ylabel("estimate - truth [deg]")
            b.legend(fontsize=8)
        a.set_title("estimator error (LOCAL_POSITION_NED / ATTITUDE vs HIL_STATE_QUATERNION)")
        b.set_xlabel("vehicle time [s]")
        for x in (a, b):
            x.grid(True, alpha=0.3)
        _save(plt, fig, out_dir / "estimator_vs_truth.png", figs)

    # -- mode timeline
    modes = log.modes()
    if not modes:
        figs.skipped.append("mode timeline: no HEARTBEAT from the autopilot in the log")
    else:
        names = sorted({m.mode for m in modes})
        colors = plt.get_cmap("tab10")
        fig, ax = plt.subplots(figsize=(10, 2.2))
        for m in modes:
            ax.barh(0, m.t_end_s - m.t_start_s, left=m.t_start_s, height=0.6,
                    color=colors(names.index(m.mode) % 10), edgecolor="k" if m.armed else "none",
                    hatch=None if m.armed else "//", label=m.mode)
            ax.text((m.t_start_s + m.t_end_s) / 2, 0, m.mode, ha="center", va="center", fontsize=8)
        ax.set_yticks([])
        ax.set_xlabel("vehicle time [s]  (hatched: disarmed)")
        ax.set_title("flight modes (HEARTBEAT)")
        _save(plt, fig, out_dir / "modes.png", figs)
    return figs
