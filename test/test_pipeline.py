"""The main job, reduced: record, train (fewer states), one grid case in closed loop over DDS,
and the report (issue 6: a CI-sized version of the whole pipeline, about 1.5 minutes)."""
import re
import subprocess
import sys

from conftest import REPO


def test_reduced_pipeline_end_to_end(tmp_path):
    out = tmp_path / 'main'
    result = subprocess.run(
        [sys.executable, '-m', 'klwind_ros.pipeline', '--out', str(out), '--states', '800',
         '--cases', '2:0.20', '--no-robustness', '--seconds', '12'],
        capture_output=True, text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    text = result.stdout
    assert '| demo_00 | 10026 of 10026 | yes |' in text
    row = next(line for line in text.splitlines() if line.startswith('| closed_loop_w2_H0.20'))
    cells = [c.strip() for c in row.strip('|').split('|')]
    assert cells[2] == '2 / 2'                                    # the winding count reached
    assert float(cells[5]) <= 0.15                                # abs(w_T - w_ref)
    assert cells[11] == '0'                                       # outside limits
    last = text.strip().splitlines()
    folder = re.search(r'output folder: (.+)', text).group(1)
    assert folder == str(out) and any('output folder' in line for line in last[-6:])
    for name in ('model.npz', 'fig6_gli_hand_distance.png', 'fig7_band_and_object.png',
                 'closed_loop_w2_H0.20'):
        assert (out / name).exists(), name
