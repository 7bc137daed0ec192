"""Whether the physics band starts clear of every solid (issue 29, deliver 1): the world built at
the holding pose, MuJoCo's collision pass run once before any step, and per solid the deepest
band contact (the band's radius included; a negative distance is a penetration).

  .venv/bin/python bench/studies/physics_start_clearance.py [--res 48@1 80@0.5 128@0.25]
      [--hands 0.20 0.30 0.40]

Prints one line per resolution and hand distance: the solids the starting band meets, deepest
first, in mm. Contact with the pegs and the object is where the band rests (a penetration of a
fraction of its 1-mm radius is the polygon's corner); a finger is not. A study tool.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from klwind_ros.core.band.physics import PhysicsWorld, Resolution  # noqa: E402
from klwind_ros.core.band.world import advance  # noqa: E402
from klwind_ros.teach.moves import holding_pose  # noqa: E402
from klwind_ros.teach.search import sequence_setup  # noqa: E402


def start_contacts(res: str, hand_m: float) -> dict[str, float]:
    """Per solid, the deepest contact distance (m) of the starting band with it."""
    import mujoco
    s = sequence_setup()
    physics = Resolution.parse(res).apply(s['physics'])
    world = PhysicsWorld(s['geom'], physics)
    home = holding_pose(s['kin'], hand_m, s['left'], s['home'])
    advance(world, s['kin'], home, s['left'], 0.0)          # builds it; no step at t = 0
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    deepest: dict[str, float] = {}
    for i in range(d.ncon):
        c = d.contact[i]
        if c.flex[0] < 0 and c.flex[1] < 0:
            continue
        geom = c.geom[1] if c.flex[0] >= 0 else c.geom[0]
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, geom) if geom >= 0 else 'band'
        deepest[name] = min(deepest.get(name, 0.0), float(c.dist))
    return dict(sorted(deepest.items(), key=lambda kv: kv[1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--res', nargs='+', default=['48@1', '80@0.5', '128@0.25'])
    p.add_argument('--hands', type=float, nargs='+', default=[0.20, 0.30, 0.40])
    args = p.parse_args(argv)
    for res in args.res:
        for hand_m in args.hands:
            found = start_contacts(res, hand_m)
            text = ', '.join(f'{k} {v * 1e3:.2f}' for k, v in found.items())
            print(f'{res} at {hand_m:.2f} m: {text} (mm)', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
