"""results_page: docs/results.md's tables rendered from the records of the runs that made them.

  python -m klwind_ros.results_page [PAGE] [--check]
  python -m klwind_ros.results_page [PAGE] --publish RUN_FOLDER SECTION

PAGE (default docs/results.md) holds sections marked

  <!-- generated: SECTION -->
  <!-- end: SECTION -->

each the Markdown of its records in results/SECTION/ beside the page: a main job's run.json,
results.json, baselines.json (``python -m klwind_ros.pipeline --docs PAGE`` publishes its
own as main_kinematic or main_physics), or a sweep's run.json, spec.json, sweep.json
(``python -m klwind_ros.sweep SPEC --out DIR --docs PAGE``). Without options every section is
rendered again from its records; --check writes nothing and exits 1 naming the sections whose
text differs from their records'; --publish copies a finished run's records (and figures) in
as SECTION's and rewrites it. Exit 2 for bad input (one line).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .data.cli import OneLineParser


def main(argv=None) -> int:
    parser = OneLineParser(prog='python -m klwind_ros.results_page',
                           description=__doc__.split('\n\n')[0],
                           epilog=__doc__.split('\n\n', 2)[2],
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('page', type=Path, nargs='?', default=Path('docs/results.md'),
                        help='the Markdown page (default docs/results.md)')
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 if a section is not its records\' text')
    parser.add_argument('--publish', nargs=2, metavar=('RUN_FOLDER', 'SECTION'),
                        help='copy a finished run\'s records in as SECTION\'s and rewrite it')
    args = parser.parse_args(argv)
    from .job import results_doc
    try:
        if args.publish:
            folder, name = args.publish
            results_doc.publish(Path(folder), args.page, name)
            print(f'{args.page}: section {name} rewritten from {folder}')
            return 0
        text = args.page.read_text()
        fresh = results_doc.render_page(args.page)
    except (ValueError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    names = results_doc.sections(text)
    stale = [n for n in names if results_doc.section_text(text, n)
             != results_doc.section_text(fresh, n)]
    if args.check:
        if stale:
            print(f'{args.page}: sections not their records\' text: {", ".join(stale)} '
                  '(python -m klwind_ros.results_page renders them)')
            return 1
        print(f'{args.page}: {len(names)} sections, each its records\' text')
        return 0
    if fresh != text:
        results_doc.write_page(args.page, fresh)
    print(f'{args.page}: {len(names)} sections rendered, {len(stale)} changed')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
