"""Record tests/data/builtin_trajectories.npz (see tests/data/README.md): every built-in scene, or
only the scenes named on the command line (the others' stored values kept)."""

import sys
import time
from pathlib import Path

import numpy as np

import redundancy
from redundancy.io.build import builtin_configs

FILE = Path("tests/data/builtin_trajectories.npz")
names = sys.argv[1:] or list(builtin_configs())
out = {k: v for k, v in np.load(FILE).items() if k.split("__")[0] not in names} if sys.argv[1:] else {}
for name in names:
    p = redundancy.load(name)
    for scheme in ("least-norm", "global-costate"):
        t = time.time()
        r = redundancy.solve(p, scheme=scheme)
        key = f"{name}__{scheme}"
        out[key + "__q"] = r.trajectory.q
        out[key + "__clearance"] = r.trajectory.clearance
        if r.trajectory.costate is not None:
            out[key + "__costate"] = r.trajectory.costate
            out[key + "__lambda0"] = r.shooting.lambda0
            out[key + "__counts"] = np.array([r.shooting.iterations, r.shooting.rollouts])
        print(key, r.trajectory.q.shape, round(time.time() - t, 2), r.min_clearance)
np.savez_compressed(FILE, **out)
