"""Every executable answers --help and -h with its usage and exits 0, doing nothing else: the
nodes once ignored the flag and started (``recorder --help`` recorded a bag)."""
import subprocess
import sys

import pytest

EXECUTABLES = ['planner', 'recorder', 'mock_baxter', 'preflight', 'band_estimator', 'trainer',
               'bag_tool', 'simulate', 'demos', 'pipeline', 'sweep', 'results_page']


@pytest.mark.parametrize('flag', ['--help', '-h'])
@pytest.mark.parametrize('module', EXECUTABLES)
def test_help_says_how_and_does_nothing(tmp_path, module, flag):
    result = subprocess.run([sys.executable, '-m', f'klwind_ros.{module}', flag],
                            capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'usage' in result.stdout.lower(), result.stdout
    assert list(tmp_path.iterdir()) == [], 'the help wrote files'
    if module in ('planner', 'recorder', 'mock_baxter', 'preflight', 'band_estimator'):
        # the parameters with their defaults, from the node's config file
        first = {'planner': 'model:', 'recorder': 'output_dir:', 'mock_baxter': 'mode:',
                 'preflight': 'listen_s:', 'band_estimator': 'start:'}
        assert first[module] in result.stdout
        assert '[INFO]' not in result.stdout + result.stderr       # no node was started
