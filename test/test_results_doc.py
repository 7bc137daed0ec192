"""docs/results.md: its tables are the records of the runs that made them (issue 35, deliver 1).

The main job's and the sweep's ``--docs`` write a section of the page from their records
(``test_pipeline.py`` runs the reduced job that way); here: the shipped page is its shipped
records rendered, sections are found and replaced exactly, and bad pages are one line."""
import json
import subprocess
import sys

import pytest

from conftest import REPO
from klwind_ros.job import results_doc
from klwind_ros.job.cases import CaseResult

PAGE = REPO / 'docs' / 'results.md'
SHIPPED = ('main_kinematic', 'main_physics', 'sweep_physics_models', 'sweep_kinematic_models')


def page_tool(*args):
    return subprocess.run([sys.executable, '-m', 'klwind_ros.results_page', *map(str, args)],
                          capture_output=True, text=True, timeout=120, cwd=REPO)


def test_the_shipped_page_is_its_records_rendered():
    result = page_tool(PAGE, '--check')
    assert result.returncode == 0, result.stdout + result.stderr
    text = PAGE.read_text()
    assert results_doc.sections(text) == list(SHIPPED)
    assert len(text.splitlines()) < 300
    for name in ('main_kinematic', 'main_physics'):
        records = PAGE.parent / 'results' / name
        rows = json.loads((records / 'results.json').read_text())
        body = results_doc.section_text(text, name)
        # every case of the run, with what it reached, is in its table
        for row in rows:
            assert f'| {row["name"]} | {row["condition"]} | {row["windings_wanted"]} / ' \
                   f'{row["windings_reached"]} |' in body, row['name']
        meta = json.loads((records / 'run.json').read_text())
        assert meta['commit'] and not meta['changed'], 'published from a committed tree'
    for name in ('sweep_physics_models', 'sweep_kinematic_models'):
        cells = json.loads((PAGE.parent / 'results' / name / 'sweep.json').read_text())
        met = sum(c['meets'] for c in cells)
        assert f'**{met} of {len(cells)} cells meet the targets**' in text


def test_a_case_record_comes_back_as_the_case():
    rows = json.loads((PAGE.parent / 'results' / 'main_physics' / 'results.json').read_text())
    for row in rows:
        assert CaseResult.from_dict(row).to_dict() == row
    with pytest.raises(ValueError, match='unknown keys: gli'):
        CaseResult.from_dict({**rows[0], 'gli': 1.0})


def test_a_section_is_replaced_and_nothing_else():
    text = ('a\n<!-- generated: one -->\nold one\n<!-- end: one -->\nb\n'
            '<!-- generated: two -->\nold two\n<!-- end: two -->\nc\n')
    new = results_doc.replace_section(text, 'two', 'new\n')
    assert new == text.replace('old two', 'new')
    assert results_doc.sections(new) == ['one', 'two']
    assert results_doc.section_text(new, 'one') == 'old one\n'
    with pytest.raises(ValueError, match='page.md: no section three'):
        results_doc.replace_section(text, 'three', '', 'page.md')


def test_bad_pages_and_records_are_one_line(tmp_path):
    page = tmp_path / 'results.md'
    result = page_tool(page, '--check')
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1
    assert str(page) in result.stderr
    page.write_text('<!-- generated: main_kinematic -->\n<!-- end: main_kinematic -->\n')
    result = page_tool(page)
    assert result.returncode == 2 and 'section main_kinematic has no records' in result.stderr
    run = tmp_path / 'run'
    run.mkdir()
    (run / 'run.json').write_text('{"kind": "lunch"}')
    result = page_tool(page, '--publish', run, 'main_kinematic')
    assert result.returncode == 2 and "kind 'lunch' is not one of" in result.stderr
    (run / 'run.json').write_text('{"kind": "main_job"}')
    result = page_tool(page, '--publish', run, 'main_kinematic')
    assert result.returncode == 2 and 'no results.json' in result.stderr
    result = page_tool(page, '--publish', run, 'main_physics')
    assert result.returncode == 2 and 'no section main_physics' in result.stderr
    assert page.read_text().count('generated') == 1          # nothing written
    bad = subprocess.run([sys.executable, '-m', 'klwind_ros.pipeline', '--docs', page,
                          '--world', 'physics', '--out', tmp_path / 'never'],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert bad.returncode == 2 and 'no section main_physics' in bad.stderr
    assert not (tmp_path / 'never').exists()                 # refused before it started
