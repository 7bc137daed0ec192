"""Results of closed-loop cases: the table and figures in the style of the paper's Fig. 6, 7."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.band.scene import rod_polyline
from .cases import CaseResult

COLUMNS = ('case', 'condition', 'windings wanted / reached', 'w_ref', 'final GLI',
           'abs(w_T - w_ref)', 'H_ref (m)', 'hand distance RMSE (m)', 'events', 'commands',
           'clamped', 'verdict')


def table(results: list[CaseResult]) -> str:
    """A Markdown table of the cases. Commands outside the URDF limits are a safety
    invariant (the limiter clips every command), not a result: :func:`invariants` says it."""
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    for r in results:
        lines.append(
            f'| {r.name} | {r.condition} | {r.windings_wanted} / {r.windings_reached} | '
            f'{r.w_ref:.2f} | {r.gli_final:.3f} | {r.gli_error:.3f} | {r.hand_ref_m:.2f} | '
            f'{r.hand_rmse_m:.3f} | {r.events} | {r.commands} | {r.clamped} | {r.verdict} |')
    return '\n'.join(lines)


def invariants(results: list[CaseResult]) -> str:
    """The safety invariants, checked on every case (they hold by construction)."""
    outside = sum(r.outside_limits for r in results)
    return (f'Safety invariants: commands outside the URDF limits {outside} of '
            f'{sum(r.commands for r in results)} (the limiter clips each command); '
            'the kinematic world cannot slip or fall off, so its events count only slack '
            'and strands through the rod.')


def write_json(results: list[CaseResult], path: Path) -> Path:
    tmp = path.with_suffix(path.suffix + '.tmp')
    tmp.write_text(json.dumps([r.to_dict() for r in results], indent=1) + '\n')
    tmp.replace(path)
    return path


def plot_cases(results: list[CaseResult], out: Path, geom, prefix: str = '') -> tuple[Path, Path]:
    """Fig. 6 style (GLI and hand distance over time, all cases) and Fig. 7 style (band and
    object at the end of each case) PNGs in ``out``; returns their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ..core.robot.kinematics import BaxterKinematics
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for r in results:
        s = r.series
        label = (f'w_ref {r.w_ref:.2f}, H_ref {r.hand_ref_m:.2f} m' if r.condition == 'grid'
                 else r.condition)
        line, = axes[0].plot(s.t_s, s.gli, label=label)
        axes[1].plot(s.hand_t_s, s.hand_m, color=line.get_color())
        axes[1].axhline(r.hand_ref_m, color=line.get_color(), ls=':', lw=0.8)
        axes[0].axhline(r.w_ref, color=line.get_color(), ls=':', lw=0.8)
    axes[0].set_ylabel('GLI')
    axes[0].set_title('a) GLI, b) hand distance, closed loop on the mock Baxter')
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel('hand distance (m)')
    axes[1].set_xlabel('time (s)')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig6 = out / f'{prefix + "_" if prefix else ""}fig6_gli_hand_distance.png'
    fig.savefig(fig6, dpi=100)
    plt.close(fig)

    kin = BaxterKinematics()
    cols = min(3, len(results))
    rows = -(-len(results) // cols)
    fig = plt.figure(figsize=(4.5 * cols, 4.6 * rows))
    for i, r in enumerate(results):
        s = r.series
        ax = fig.add_subplot(rows, cols, i + 1, projection='3d')
        rod = rod_polyline(kin.gripper_poses(s.right_end, s.left_end)[0], geom)
        band = np.vstack([s.band, s.band[:1]])
        ax.plot(*band.T, color='tab:blue', lw=1.5, label='band')
        ax.plot(*rod.T, color='tab:red', lw=4, label='object')
        title = r.name if r.condition == 'grid' else r.condition
        ax.set_title(f'{title}\nGLI {r.gli_final:.2f}', fontsize=9)
        ax.set_box_aspect((1, 1, 1))
        center, span = rod.mean(axis=0), 0.2
        ax.set_xlim(center[0] - span, center[0] + span)
        ax.set_ylim(center[1] - span, center[1] + span)
        ax.set_zlim(center[2] - span, center[2] + span)
        if i == 0:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig7 = out / f'{prefix + "_" if prefix else ""}fig7_band_and_object.png'
    fig.savefig(fig7, dpi=100)
    plt.close(fig)
    return fig6, fig7
