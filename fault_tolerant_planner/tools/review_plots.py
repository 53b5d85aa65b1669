"""PNG figures of ``ftplanner review`` (matplotlib, Agg backend); see ``review.py``."""

from pathlib import Path

from fault_tolerant_planner.tools.review_analysis import Review
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 110
THIS_COLOR, BASELINE_COLOR, MEASURED_COLOR = 'C0', '0.55', 'C1'
MIN_BAR_RAD_S = 1e-7   # |jump| bars below this (round-off) fall under the log axis


def run_label(review: Review, role: str) -> str:
    """``role (folder/file)`` for a legend."""
    return f'{role} ({"/".join(Path(review.figures["source"]["path"]).parts[-2:])})'


def time_label(review: Review) -> str:
    """Return the time axis' label: task time, or from the first command or joint state."""
    source = review.figures['source'].get('ticks_from') or 'first recorded command'
    if source == 'planner/task_time':
        return 't  [s] task time (planner/task_time)'
    return f't  [s] from the {source}'


def write_review_plots(review: Review, folder: str | Path,
                       baseline: Review | None = None) -> list[Path]:
    """
    Write the review's PNG files into ``folder``; return the paths written.

    The zoom around the lock and the jumps are left out without a lock, the c(t) figure when
    neither run recorded ``planner/coefficient``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [_joint_velocities(review, baseline, folder / 'review_joint_velocities.png')]
    window = _zoom_window(review)
    if window is not None:
        written.append(_joint_velocities(review, baseline,
                                         folder / 'review_joint_velocities_zoom.png', window))
    written.append(_deviation(review, baseline, folder / 'review_deviation.png'))
    if any(r is not None and 'coefficient' in r.series for r in (review, baseline)):
        written.append(_coefficient(review, baseline, folder / 'review_coefficient.png'))
    if any(r is not None and r.figures.get('jump') for r in (review, baseline)):
        written.append(_jumps(review, baseline, folder / 'review_jumps.png'))
    return written


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _mark_lock(ax, review: Review, color: str = 'C3', label: str | None = None) -> None:
    """
    Vertical lines of every lock: message (dotted), locked set (dash-dot), switch (dashed).

    :param label: legend text prefix (e.g. ``this run``); None: no legend entries (the first
        lock's lines carry them).
    """
    rows = review.figures.get('locks') or [{'lock': review.figures.get('lock')}]
    for number, row in enumerate(rows):
        lock = row['lock'] or {}
        for key, style, text in (('lock_message_time_s', ':', 'lock message'),
                                 ('locked_joints_time_s', '-.', 'planner/locked_joints'),
                                 ('switch_time_s', '--', 'planner switch')):
            if lock.get(key) is not None:
                ax.axvline(lock[key], color=color, ls=style, lw=1.0,
                           label=None if label is None or number else f'{label}: {text}')


def _lock_title(review: Review) -> str:
    rows = review.figures.get('locks') or []
    if not rows:
        return 'no lock in the log'
    if len(rows) > 1:
        return f'{len(rows)} locks: ' + ', '.join(
            f'{r["lock"]["joint"]} ({_switch_text(r["lock"], "switch ")})' for r in rows)
    return f'{rows[0]["lock"]["joint"]} locked, {_switch_text(rows[0]["lock"])}'


def _switch_text(lock: dict, prefix: str = 'switch at t = ') -> str:
    switch = lock.get('switch_time_s')
    return 'no switch found' if switch is None else f'{prefix}{switch:.2f} s'


def _zoom_window(review: Review) -> tuple[float, float] | None:
    """From 0.25 s before the lock message to 0.3 s after the switch, s (None: no lock)."""
    lock = review.figures.get('lock') or {}
    times = [lock.get(k) for k in ('lock_message_time_s', 'locked_joints_time_s',
                                   'switch_time_s') if lock.get(k) is not None]
    return (min(times) - 0.25, max(times) + 0.3) if times else None


def _joint_velocities(review: Review, baseline: Review | None, path: Path,
                      window: tuple[float, float] | None = None) -> Path:
    """One panel per joint: commanded steps, measured samples, lock marks (rad/s over s)."""
    joints = review.figures['joints']
    columns = 2
    rows = (len(joints) + 1 + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(12, 2.3 * rows), sharex=True,
                             constrained_layout=True)
    axes = axes.ravel()
    states, commands = review.series.get('states'), review.series.get('commands')
    other = baseline.series.get('commands') if baseline is not None else None
    locked = [joint for row in review.figures.get('locks') or []
              for joint in row['lock']['locked_joints']]
    marker = 'o' if window is not None else None
    for k, joint in enumerate(joints):
        ax = axes[k]
        if other is not None and joint in baseline.figures['joints']:
            column = baseline.figures['joints'].index(joint)
            ax.step(other[0], other[1][:, column], where='post', color=BASELINE_COLOR,
                    ls='--', lw=1.0, label=run_label(baseline, 'baseline') + ', commanded')
        ax.plot(states[0], states[1][:, k], color=MEASURED_COLOR, lw=2.2, alpha=0.55,
                marker=marker, ms=3, label='measured (joint_states)')
        if commands is not None:
            ax.step(commands[0], commands[1][:, k], where='post', color=THIS_COLOR, lw=1.0,
                    label='commanded (joint_commands), held to the next command')
        _mark_lock(ax, review, label='this run' if k == 0 else None)
        if baseline is not None:
            _mark_lock(ax, baseline, color=BASELINE_COLOR,
                       label='baseline' if k == 0 else None)
        if window is not None:
            ax.set_xlim(*window)
            _fit_y(ax, [s for s in (states, commands, other) if s is not None], k, window)
        _floor_y_range(ax)
        ax.set_ylabel(f'{joint} (locked)  [rad/s]' if joint in locked else f'{joint}  [rad/s]',
                      color='C3' if joint in locked else 'black')
        ax.grid(alpha=0.3)
    legend_ax = axes[len(joints)]
    handles, labels = axes[0].get_legend_handles_labels()
    legend_ax.legend(handles, labels, loc='center', frameon=False)
    legend_ax.axis('off')
    for ax in axes[len(joints) + 1:]:
        ax.axis('off')
    for ax in axes[max(0, len(joints) - columns):len(joints)]:
        ax.set_xlabel(time_label(review))
        ax.xaxis.set_tick_params(labelbottom=True)
    zoom = '' if window is None else ', around the lock'
    fig.suptitle(f'Joint velocities, commanded and measured{zoom} (cf. Fig. 6): '
                 f'{_lock_title(review)}')
    return _save(fig, path)


def _fit_y(ax, series: list, column: int, window: tuple[float, float]) -> None:
    """Y limits from the samples inside the time window (5 % margin)."""
    values = np.concatenate([v[(t >= window[0]) & (t <= window[1]), column]
                             for t, v in series if column < v.shape[1]])
    values = values[np.isfinite(values)]
    if len(values):
        low, high = values.min(), values.max()
        margin = 0.05 * (high - low) or 1e-6
        ax.set_ylim(low - margin, high + margin)


def _floor_y_range(ax, floor_rad_s: float = 1e-4) -> None:
    """Show a joint that barely moves (round-off only) as flat, not as noise."""
    low, high = ax.get_ylim()
    if high - low < floor_rad_s:
        middle = 0.5 * (low + high)
        ax.set_ylim(middle - floor_rad_s / 2, middle + floor_rad_s / 2)


def _deviation(review: Review, baseline: Review | None, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(12, 4.8), constrained_layout=True)
    drawn = False
    for run, role, style in ((review, 'this run', '-'), (baseline, 'baseline', '--')):
        if run is None:
            continue
        sources = (('deviation_planner', 'planner topics'),
                   ('deviation_fk', 'FK of joint_states'))
        key, source = next(((k, s) for k, s in sources if k in run.series), (None, None))
        if key is None:
            continue
        t, deviation = run.series[key]
        for axis, name in enumerate('xyz'):
            ax.plot(t, deviation[:, axis] * 1e3, color=f'C{axis}', ls=style,
                    label=f'{name}, {run_label(run, role)}, {source}')
        drawn = True
    _mark_lock(ax, review, label='this run')
    if baseline is not None:
        _mark_lock(ax, baseline, color=BASELINE_COLOR, label='baseline')
    ax.axhline(0.0, color='0.3', lw=0.6)
    ax.set_xlabel(time_label(review))
    ax.set_ylabel('end-effector deviation actual - desired  [mm]')
    ax.set_title('End-effector position deviation (cf. Fig. 7)'
                 + ('' if drawn else ': no desired positions in the log'))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='center left', bbox_to_anchor=(1.01, 0.5))
    return _save(fig, path)


def _coefficient(review: Review, baseline: Review | None, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(12, 4.5), constrained_layout=True)
    for run, role, color, style in ((review, 'this run', THIS_COLOR, '-'),
                                    (baseline, 'baseline', BASELINE_COLOR, '--')):
        if run is not None and 'coefficient' in run.series:
            t, c = run.series['coefficient']
            ax.plot(t, c, color=color, ls=style, lw=1.5, label=run_label(run, role))
    _mark_lock(ax, review, label='this run')
    ax.set_xlabel(time_label(review))
    ax.set_ylabel('c in use  [rad$^2$/(m$^3$ s)]')
    ax.set_title('Coefficient c_k(t) used by the planner (planner/coefficient)')
    ax.ticklabel_format(axis='y', style='sci', scilimits=(-3, 3))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='center left', bbox_to_anchor=(1.01, 0.5))
    return _save(fig, path)


def _jump_values(review: Review, key: str, joints: list[str]) -> np.ndarray:
    jump = (review.figures.get('jump') or {}).get(key) or {}
    values = jump.get('jump_rad_s')
    if values is None:
        return np.full(len(joints), np.nan)
    own = review.figures['joints']
    return np.array([np.nan if j not in own or values[own.index(j)] is None
                     else values[own.index(j)] for j in joints])


def _jumps(review: Review, baseline: Review | None, path: Path) -> Path:
    """Bars per joint: signed jumps (linear) and their magnitudes (log), rad/s."""
    joints = review.figures['joints']
    bars = [(review, 'this run', 'commanded', THIS_COLOR, None),
            (review, 'this run', 'measured', MEASURED_COLOR, None)]
    if baseline is not None:
        bars = [(baseline, 'baseline', 'commanded', BASELINE_COLOR, None),
                (baseline, 'baseline', 'measured', BASELINE_COLOR, '//')] + bars
    fig, (signed, magnitude) = plt.subplots(2, 1, figsize=(9, 7), sharex=True,
                                            constrained_layout=True)
    width = 0.8 / len(bars)
    x = np.arange(len(joints))
    for i, (run, role, key, color, hatch) in enumerate(bars):
        values = _jump_values(run, key, joints)
        where = x + (i - (len(bars) - 1) / 2) * width
        style = {'color': color, 'hatch': hatch, 'lw': 0.5,
                 'edgecolor': 'white' if hatch is None else '0.2'}
        signed.bar(where, values, width, label=f'{run_label(run, role)}, {key}', **style)
        magnitude.bar(where, np.abs(values), width, **style)
    signed.axhline(0.0, color='0.3', lw=0.6)
    signed.set_ylabel('jump  [rad/s]')
    signed.ticklabel_format(axis='y', style='sci', scilimits=(-2, 2))
    signed.legend(fontsize=8)
    magnitude.set_yscale('log')
    magnitude.set_ylim(bottom=MIN_BAR_RAD_S)
    magnitude.set_ylabel('|jump|  [rad/s], log scale')
    magnitude.set_xticks(x, joints)
    magnitude.set_xlabel(f'joint (|jump| below {MIN_BAR_RAD_S:.0e} rad/s is round-off, not '
                         'drawn)')
    for ax in (signed, magnitude):
        ax.grid(axis='y', alpha=0.3)
    runs = ((review, 'this run'), (baseline, 'baseline'))
    norms = ', '.join(f'{role} {_norm(run)}' for run, role in runs if run is not None)
    fig.suptitle(f'Joint velocity jumps at the switch\nnorm of the commanded jump: {norms}')
    return _save(fig, path)


def _norm(review: Review) -> str:
    value = ((review.figures.get('jump') or {}).get('commanded') or {}).get('norm_rad_s')
    return 'n/a' if value is None else f'{value:.3e} rad/s'
