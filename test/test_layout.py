"""The layout's promises: the core and the offline tools run without ROS."""
import subprocess
import sys

import pytest

from conftest import REPO

ROS_FREE = ['klwind_ros.trainer', 'klwind_ros.simulate', 'klwind_ros.demos',
            'klwind_ros.bag_tool', 'klwind_ros.core.simulation',
            'klwind_ros.core.control.controller', 'klwind_ros.core.synthetic.teacher',
            'klwind_ros.data.training', 'klwind_ros.topics']


@pytest.mark.parametrize('module', ROS_FREE)
def test_imports_no_rclpy(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'sensor_msgs', 'std_msgs')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]', out.stdout


def test_core_has_no_ros_import():
    for path in (REPO / 'klwind_ros' / 'core').rglob('*.py'):
        text = path.read_text()
        for name in ('rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs'):
            assert f'import {name}' not in text and f'from {name}' not in text, (path, name)
