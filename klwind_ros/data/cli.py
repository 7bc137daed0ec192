"""What the command-line tools share: bad arguments get one line and exit status 2."""
from __future__ import annotations

import argparse
import sys

EXIT_USAGE = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (``prog: error: ...``), exit status 2;
    ``--help`` shows the usage."""

    def error(self, message: str):
        print(f'{self.prog}: error: {message}', file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def parse_settings(items) -> dict:
    """``NAME=VALUE ...`` (the benches' ``--set``) as planner settings, each value read as its
    setting's type (a boolean as ``true``/``false``, an integer, a float); ValueError naming
    the item for an unknown name or an unreadable value."""
    import dataclasses

    from ..core.control.config import PlannerConfig
    types = {f.name: type(f.default) for f in dataclasses.fields(PlannerConfig)}
    settings = {}
    for item in items:
        name, sep, value = item.partition('=')
        if not sep or name not in types:
            raise ValueError(f'--set {item}: not NAME=VALUE with a planner setting\'s name')
        kind = types[name]
        try:
            if kind is bool:
                if value.lower() not in ('true', 'false', '1', '0'):
                    raise ValueError(value)
                settings[name] = value.lower() in ('true', '1')
            else:                       # every other setting is an int or a float
                settings[name] = kind(value)
        except ValueError:
            raise ValueError(f'--set {item}: {value!r} is not a {kind.__name__}') from None
    return settings
