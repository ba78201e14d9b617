"""Validation cases of the CFD-DEM particles: a binary head-on collision.

``hcsflow validate dem-collision --restitution E --phi P [--json]`` runs two spheres in a large
periodic box towards each other with LIGGGHTS and the contact parameters of the paper's
eqs. 1-2 for (P, E), and prints the measured restitution ``-v_rel_after/v_rel_before`` and the
contact duration. The run happens in a child process (LIGGGHTS ends its process on errors).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def _collision_in_process(restitution: float, phi: float, dem_substeps: int,
                          speed: float, work: Path) -> dict[str, float]:
    from hcsflow.backends.cfd_dem.liggghts import Liggghts
    from hcsflow.backends.cfd_dem.solver import (
        CFDDEMCase,
        CFDDEMSettings,
        render_input,
        write_data_file,
    )
    from hcsflow.dem import dem_parameters

    box = 10.0
    gap = 0.05
    x = np.array([[box / 2 - 0.5 - gap / 2, box / 2, box / 2],
                  [box / 2 + 0.5 + gap / 2, box / 2, box / 2]])
    v = np.array([[speed / 2, 0.0, 0.0], [-speed / 2, 0.0, 0.0]])
    case = CFDDEMCase(phi=phi, restitution=restitution, re_t0=1.0, box_length=box, t_end=1.0,
                      granular=True)
    settings = CFDDEMSettings(dem_substeps=dem_substeps)
    data = work / "pair.data"
    write_data_file(data, x, v, box)
    dem = dem_parameters(phi, restitution, dem_substeps=dem_substeps)
    n_steps = int(np.ceil((gap / speed + 3 * dem.dt_coll) / dem.dt_dem))
    contact_steps = 0
    with Liggghts(str(work / "liggghts.log")) as lmp:
        lmp.commands(render_input(case, settings, data))
        lmp.command("run 0 pre yes post no")
        for _ in range(n_steps):
            lmp.command("run 1 pre no post no")
            a = lmp.atoms()
            order = np.argsort(a.ids)
            xs = a.x[order]
            if xs[1, 0] - xs[0, 0] < 1.0:
                contact_steps += 1
        a = lmp.atoms()
        order = np.argsort(a.ids)
        vs = a.v[order]
    v_rel_after = vs[1, 0] - vs[0, 0]
    return {"restitution_set": restitution, "restitution": float(v_rel_after / speed),
            "contact_time": contact_steps * dem.dt_dem, "dt_coll": dem.dt_coll,
            "dt_dem": dem.dt_dem, "phi": phi, "speed": speed}


def binary_collision(restitution: float, phi: float = 0.2, dem_substeps: int = 20,
                     speed: float = 1.0) -> dict[str, float]:
    """Measured restitution and contact time of one head-on collision (in a child process)."""
    cmd = [sys.executable, "-m", "hcsflow.backends.cfd_dem.validate", str(restitution), str(phi),
           str(dem_substeps), str(speed)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"collision run failed ({proc.returncode}):\n{proc.stdout[-2000:]}"
                           f"\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _validate_cli(args) -> int:
    from hcsflow.schema import ConfigError, check_setting, check_value

    check_value("restitution", args.restitution, "--restitution")
    check_value("phi", args.phi, "--phi")
    check_setting("cfd_dem", "dem_substeps", args.dem_substeps, "--dem-substeps")
    if not args.speed > 0:
        raise ConfigError(f"--speed = {args.speed!r} is not allowed: it must be a number > 0")
    res = binary_collision(args.restitution, args.phi, args.dem_substeps, args.speed)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"restitution set {res['restitution_set']:g}, measured {res['restitution']:.5f} "
              f"({100 * (res['restitution'] / res['restitution_set'] - 1):+.3f}%); contact "
              f"{res['contact_time']:.5g} (dt_coll {res['dt_coll']:.5g})")
    return 0


def add_validate_parser(validate) -> None:
    p = validate.add_parser("dem-collision", help="binary head-on collision of the DEM contact")
    p.add_argument("--restitution", type=float, default=0.9)
    p.add_argument("--phi", type=float, default=0.2,
                   help="solids fraction that sets tau_coll and so the spring (eqs. 1-2)")
    p.add_argument("--dem-substeps", type=int, default=20)
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_validate_cli)


if __name__ == "__main__":
    e, phi, speed = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[4])
    sub = int(sys.argv[3])
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(_collision_in_process(e, phi, sub, speed, Path(tmp))))
