"""sweep: models x conditions x controllers in the core closed loop, on a Dask cluster.

  python -m klwind_ros.sweep SPEC.yaml --out DIR [--address tcp://HOST:8786] [--workers N]

SPEC.yaml (every key optional):

  world: physics            # a world profile (config/profiles.yaml): its demonstrations,
                            # physics and planner settings, its case lengths
  states: [3000, 6000]      # latent states of the models, each ...
  seeds: [0, 1, 2]          # ... with each trainer seed (trained here, on the profile's set)
  iterations: 20            # EM iterations (default the trainer's)
  conditions: [grid]        # grid, all, or conditions by name ('command latency 30 ms')
  controllers: [kl]         # kl, replay, replay-closed-loop
  settings: {stall_push_s: 0.0}   # planner settings on top of each model's profile
  seconds: 20.0             # a case's length (default the profile's)

Each model and each cell (a model, a condition, a controller) is a Dask task; the cells wait
for their model. A local cluster of --workers processes (default one per core) unless
--address names a running scheduler (``dask scheduler`` on one machine, ``dask worker
tcp://HOST:8786`` on the others, each with klwind_ros and the demonstrations at the same
paths). Progress is printed as cells finish; every model and cell is written to DIR when it
is done, and the sweep started again with the same spec on DIR runs only what is missing.
At the end DIR/sweep.md holds the table (and per model how many cells met the targets: the
intended count, abs(w_T - w_ref) <= 0.15, no event but slip) and DIR/sweep.json every cell.
With --docs PAGE the section sweep_<SPEC's file name> of PAGE (docs/results.md) is rewritten
from the sweep's records (``python -m klwind_ros.results_page``).
Exit 0 when every cell met them, 1 when some did not, 2 for bad input.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .data.cli import OneLineParser


def main(argv=None) -> int:
    parser = OneLineParser(prog='python -m klwind_ros.sweep', description=__doc__.split('\n\n')[0],
                           epilog=__doc__.split('\n\n', 2)[2],
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('spec', type=Path, help='the sweep (YAML, keys above)')
    parser.add_argument('--out', type=Path, required=True,
                        help='output folder (a sweep started again on it resumes)')
    parser.add_argument('--address', help='a running Dask scheduler (default: a local cluster)')
    parser.add_argument('--workers', type=int, help='local cluster processes (default: one '
                        'per core)')
    parser.add_argument('--docs', type=Path, metavar='PAGE',
                        help='at the end, rewrite the section sweep_<SPEC\'s name> of PAGE '
                        '(docs/results.md) from this sweep (python -m klwind_ros.results_page)')
    args = parser.parse_args(argv)
    from .job import results_doc
    from .job.sweep import load_spec, run, table
    section = f'sweep_{args.spec.stem}'
    try:
        if args.workers is not None and args.workers < 1:
            raise ValueError(f'--workers {args.workers}: at least 1')
        if args.docs is not None:
            results_doc.check_section(args.docs, section)
        spec = load_spec(args.spec)
        command = ' '.join(['python -m klwind_ros.sweep', str(args.spec), '--out',
                            str(args.out)])
        results = run(spec, args.out, args.address, args.workers,
                      log=lambda line: print(line, flush=True), command=command)
    except (ValueError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print('\n' + table(results))
    print(f'\n{args.out / "sweep.md"}, {args.out / "sweep.json"}')
    if args.docs is not None:
        results_doc.publish(args.out, args.docs, section)
        print(f'{args.docs}: section {section} rewritten from {args.out}')
    return 0 if all(r['meets'] for r in results) else 1


if __name__ == '__main__':
    raise SystemExit(main())
