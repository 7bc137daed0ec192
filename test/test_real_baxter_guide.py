"""docs/real_baxter.md's commands, run as written against the mock (issue 37): the guide
cannot drift from the code.

Each block after a ``<!-- check: ... -->`` line is acted on in the guide's order, in one work
folder: ``run exit=N`` runs each line to completion and wants exit status N (``any``: 0 or 1,
a result rather than an error); ``start until="TEXT" [wait_s=S]`` starts it in the background
and waits for TEXT in its output (then S seconds more); ``stop last`` / ``stop all`` stop the
latest one / every one started (SIGINT, as Ctrl-C); ``file NAME`` writes the block to NAME.
The only rewrite: ``ros2 run klwind_ros X`` is ``python -m klwind_ros.X`` (there is no ros2
CLI here; the ros2 run contract itself is test_colcon_contract.py's).
"""
import re
import shlex
import signal
import subprocess
import sys
import time

from conftest import REPO

GUIDE = REPO / 'docs' / 'real_baxter.md'
MARK = re.compile(r'<!-- check: (\w+)(.*?) -->')
OPTION = re.compile(r'(\w+)=(?:"([^"]*)"|(\S+))')


def steps(text: str):
    """(action, options, argument, block lines) per checked block, in order."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines):
        m = MARK.match(line.strip())
        if not m:
            continue
        action, rest = m.group(1), m.group(2).strip()
        options = {k: a or b for k, a, b in OPTION.findall(rest)}
        argument = OPTION.sub('', rest).strip()
        block = []
        if action in ('run', 'start', 'file'):
            j = i + 1
            assert lines[j].startswith('```'), f'line {j + 1}: a fenced block after the mark'
            j += 1
            while not lines[j].startswith('```'):
                block.append(lines[j])
                j += 1
        out.append((action, options, argument, block))
    return out


def command(line: str) -> list[str]:
    """The line for bash (globs and quotes as a user's shell has them), ``exec``'d so that
    SIGINT reaches the node itself."""
    python = shlex.quote(sys.executable)
    m = re.match(r'ros2 run klwind_ros (\w+)(.*)', line)
    if m:
        line = f'{python} -m klwind_ros.{m.group(1)}{m.group(2)}'
    elif line.startswith('python '):
        line = python + line[len('python'):]
    else:
        raise AssertionError(f'not a command this test can run: {line}')
    return ['bash', '-c', 'exec ' + line]


def test_the_guide_marks_every_mock_step():
    """The rehearsal has its steps: the mock, a recording, training, the preflight, a
    simulation of the planner's file, a dry run, an armed recorded run, its score."""
    acted = ' '.join(' '.join(b) for _, _, _, b in steps(GUIDE.read_text()))
    for name in ('mock_baxter', 'recorder', 'trainer', 'preflight', 'klwind_ros.simulate',
                 'dry_run', 'planner', 'bag_tool score'):
        assert name in acted, name


def test_the_rehearsal_runs_as_written(tmp_path):
    (tmp_path / 'bags' / 'teach').mkdir(parents=True)
    for demo in sorted((REPO / 'bags').glob('demo_*')):
        (tmp_path / 'bags' / 'teach' / demo.name).symlink_to(demo)
    started = []
    logs = []

    def stop(procs):
        for proc, log in reversed(procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            started.remove((proc, log))
    try:
        for action, options, argument, block in steps(GUIDE.read_text()):
            if action == 'file':
                (tmp_path / argument).write_text('\n'.join(block) + '\n')
            elif action == 'run':
                for line in block:
                    result = subprocess.run(command(line), capture_output=True, text=True,
                                            cwd=tmp_path, timeout=600)
                    want = options['exit']
                    ok = (result.returncode in (0, 1) if want == 'any'
                          else result.returncode == int(want))
                    assert ok, (line, result.returncode, result.stdout[-3000:],
                                result.stderr[-3000:])
            elif action == 'start':
                line, = block
                log = tmp_path / f'started_{len(logs)}.log'
                logs.append(log)
                handle = open(log, 'w')
                proc = subprocess.Popen(command(line), stdout=handle, stderr=subprocess.STDOUT,
                                        cwd=tmp_path)
                started.append((proc, log))
                deadline = time.monotonic() + 90
                while options['until'] not in log.read_text():
                    assert proc.poll() is None, (line, log.read_text()[-3000:])
                    assert time.monotonic() < deadline, (line, log.read_text()[-3000:])
                    time.sleep(0.1)
                time.sleep(float(options.get('wait_s', 0)))
            elif action == 'stop':
                stop(started[-1:] if argument == 'last' else list(started))
    finally:
        stop(list(started))
    # the armed run did what a run does: the planner commanded (for at least 5 of the 14 s
    # after its policy was solved: discovery on a loaded host takes seconds), the mock's arm
    # held the hand distance, and the score says so
    import json
    score_line = next(line for _, _, _, b in steps(GUIDE.read_text()) for line in b
                      if 'bag_tool score' in line)
    result = subprocess.run(command(score_line + ' --json score.json'), capture_output=True,
                            text=True, cwd=tmp_path, timeout=300)
    assert result.returncode in (0, 1), result.stderr
    scored = json.loads((tmp_path / 'score.json').read_text())
    assert scored['measured_by'] == 'band' and scored['commands'] > 500, scored
    assert scored['hand_rmse_m'] < 0.05, scored
