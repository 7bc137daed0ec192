"""Results of closed-loop cases: the table and figures in the style of the paper's Fig. 6, 7."""
from __future__ import annotations

import json
from pathlib import Path

from ..core.band.scene import rod_polyline
from .cases import CaseResult
from .snapshot import draw_3d

COLUMNS = ('case', 'condition', 'windings wanted / reached', 'w_ref', 'final GLI',
           'abs(w_T - w_ref)', 'H_ref (m)', 'hand distance RMSE (m)', 'events',
           'tension while winding, median / max (N)', 'tension at the end (N)',
           'commands', 'clamped', 'verdict')


def table(results: list[CaseResult]) -> str:
    """A Markdown table of the cases. Commands outside the URDF limits are a safety
    invariant (the limiter clips every command), not a result: :func:`invariants` says it."""
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    for r in results:
        lines.append(
            f'| {r.name} | {r.condition} | {r.windings_wanted} / {r.windings_reached} | '
            f'{r.w_ref:.2f} | {r.gli_final:.3f} | {r.gli_error:.3f} | {r.hand_ref_m:.2f} | '
            f'{r.hand_rmse_m:.3f} | {r.events}{_first_events(r)} | '
            f'{_tension(r.tension_winding_median_n, r.tension_winding_max_n)} | '
            f'{_tension(r.tension_final_n)} | '
            f'{r.commands} | {r.clamped} | {r.verdict} |')
    return '\n'.join(lines)


def replay_record(name: str, recorded: int, source: int, identical: bool, series) -> dict:
    """Stage 1's check of one demonstration (its :class:`BandSeries` as recorded), for
    run.json and :func:`replay_table`."""
    return {'name': name, 'recorded': recorded, 'source': source, 'identical': identical,
            'band_samples': len(series.gli), 'gli_start': float(series.gli[0]),
            'gli_end': float(series.gli[-1]),
            'hand_min_m': float(series.hand_distance_m.min()),
            'hand_max_m': float(series.hand_distance_m.max()), 'events': len(series.events)}


def replay_table(records: list[dict]) -> str:
    """Stage 1 as a Markdown table: each replayed demonstration recorded message by
    message, and what its band did."""
    lines = ['| demonstration | joint states recorded | identical | band samples | GLI start '
             '-> end | winding levels reached | hand distance (m) | events |',
             '|---|---|---|---|---|---|---|---|']
    for r in records:
        turns = int(round(r['gli_end'] - r['gli_start']))
        lines.append(f'| {r["name"]} | {r["recorded"]} of {r["source"]} | '
                     f'{"yes" if r["identical"] else "NO"} | {r["band_samples"]} | '
                     f'{r["gli_start"]:.2f} -> {r["gli_end"]:.2f} | {turns} | '
                     f'{r["hand_min_m"]:.2f}-{r["hand_max_m"]:.2f} | {r["events"]} |')
    return '\n'.join(lines)


def _tension(*values) -> str:
    """Newtons, ' / '-joined; '-' where the world models no tension (the kinematic one)."""
    if any(v is None for v in values):
        return '-'
    return ' / '.join(f'{v:.2f}' for v in values)


def _first_events(r: CaseResult) -> str:
    return f' ({", ".join(r.event_names[:3])})' if r.event_names else ''


def invariants(results: list[CaseResult], world: str = 'kinematic') -> str:
    """The safety invariants, checked on every case (they hold by construction)."""
    outside = sum(r.outside_limits for r in results)
    text = (f'Safety invariants: commands outside the URDF limits {outside} of '
            f'{sum(r.commands for r in results)} (the limiter clips each command).')
    if world == 'kinematic':
        text += (' The kinematic world cannot slip or fall off: its events count only slack '
                 'and strands through the rod, and a winding there is no physical one.')
    return text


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
    # the third panel where the world models the band's tension (physics): the force H_ref
    # sets during the winding
    tension = any(r.series.tension_n is not None for r in results)
    fig, axes = plt.subplots(3 if tension else 2, 1, figsize=(8, 9.5 if tension else 7),
                             sharex=True)
    for r in results:
        s = r.series
        label = (f'w_ref {r.w_ref:.2f}, H_ref {r.hand_ref_m:.2f} m' if r.condition == 'grid'
                 else r.condition)
        line, = axes[0].plot(s.t_s, s.gli, label=label)
        axes[1].plot(s.hand_t_s, s.hand_m, color=line.get_color())
        axes[1].axhline(r.hand_ref_m, color=line.get_color(), ls=':', lw=0.8)
        axes[0].axhline(r.w_ref, color=line.get_color(), ls=':', lw=0.8)
        if tension and s.tension_n is not None:
            axes[2].plot(s.tension_t_s, s.tension_n, color=line.get_color(), lw=0.8)
    axes[0].set_ylabel('GLI')
    axes[0].set_title('a) GLI, b) hand distance' + (', c) band tension' if tension else '')
                      + ', closed loop on the mock Baxter')
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel('hand distance (m)')
    if tension:
        axes[2].set_ylabel('band tension (N)')
    axes[-1].set_xlabel('time (s)')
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
        title = r.name if r.condition == 'grid' else r.condition
        draw_3d(ax, s.band, rod, f'{title}\nGLI {r.gli_final:.2f}')
        if i == 0:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig7 = out / f'{prefix + "_" if prefix else ""}fig7_band_and_object.png'
    fig.savefig(fig7, dpi=100)
    plt.close(fig)
    return fig6, fig7
