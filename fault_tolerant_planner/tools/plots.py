"""PNG analogues of the paper's Figures 5-9 (matplotlib, Agg backend)."""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, folder: Path, name: str) -> Path:
    path = folder / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_reproduction_plots(raw: dict, folder: str | Path) -> list[Path]:
    """Write fig5..fig9 PNGs for the results of :func:`reproduce.reproduce`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    result, before, after = raw['result'], raw['before'], raw['after']
    unknown, s42 = raw['unknown'], raw['s42']
    written = []

    fig, ax = plt.subplots(figsize=(7, 4))
    feasible = result.grid_feasible
    ax.plot(result.grid, result.grid_jump_norm, color='0.7', label='infeasible c')
    ax.plot(np.where(feasible, result.grid, np.nan), result.grid_jump_norm, color='C0',
            label='feasible c')
    ax.axvline(result.c, color='C3', ls='--', label=f'optimal c = {result.c:.3e}')
    ax.set_xlabel('c  [rad$^2$/(m$^3$ s)]')
    ax.set_ylabel('objective f = ||jump||  [rad/s]')
    ax.set_title(f'Fig. 5: objective vs c, lock of {s42.lock_joint} at {s42.lock_time} s')
    ax.legend()
    written.append(_save(fig, folder, 'fig5_objective_vs_c.png'))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    t = np.append(before.times, before.times[-1] + before.dt)
    for ax, joint in zip(axes, (s42.lock_index, s42.lock_index + 1)):
        ax.step(t, before.qd[:, joint], where='pre', label='c = 0')
        ax.step(t, after.qd[:, joint], where='pre', label=f'c = {result.c:.3e}')
        ax.axvline(s42.lock_time, color='0.5', ls=':', label='lock')
        ax.set_xlabel('t  [s]')
        ax.set_ylabel(f'qd of {s42.arm.joint_names[joint]}  [rad/s]')
        ax.legend()
    fig.suptitle('Fig. 6: joint velocities, locked joint (left) and a healthy one (right)')
    written.append(_save(fig, folder, 'fig6_joint_velocities.png'))

    fig, ax = plt.subplots(figsize=(7, 4))
    for axis, name in enumerate('xyz'):
        ax.plot(after.times, after.deviation[:, axis] * 1e3, label=name)
    ax.axvline(s42.lock_time, color='0.5', ls=':', label='lock')
    ax.set_xlabel('t  [s]')
    ax.set_ylabel('end-effector deviation  [mm]')
    ax.set_title('Fig. 7: position deviation with the optimal c')
    ax.legend()
    written.append(_save(fig, folder, 'fig7_position_deviation.png'))

    fig, ax = plt.subplots(figsize=(7, 4))
    samples, fit = unknown.samples, unknown.fit
    ts = np.linspace(0, unknown.sweep_after.times[-1], 400)
    ax.plot(samples.times, samples.c, 'o', label='optimal c at sampled t_f')
    ax.plot(ts, fit.function.polynomial(ts), color='0.6', ls='--', label='fitted polynomial')
    ax.plot(ts, fit.function(ts), color='C3', label='c_k(t) with segment points')
    ax.set_xlabel('t  [s]')
    ax.set_ylabel('c  [rad$^2$/(m$^3$ s)]')
    ax.set_title(f'Fig. 8: samples and fitted c_k(t) (order {fit.order})')
    ax.legend()
    written.append(_save(fig, folder, 'fig8_coefficient_function.png'))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(unknown.sweep_before.times, unknown.sweep_before.jump_norm, label='c = 0')
    ax.plot(unknown.sweep_after.times, unknown.sweep_after.jump_norm, label='c_k(t)')
    ax.set_xlabel('lock time t_f  [s]')
    ax.set_ylabel('||jump||  [rad/s]')
    ax.set_title('Fig. 9: velocity jump at every lock time')
    ax.legend()
    written.append(_save(fig, folder, 'fig9_jump_vs_lock_time.png'))
    return written
