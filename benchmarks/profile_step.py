"""Profile the rollouts of one scene: ``python benchmarks/profile_step.py SCENE [--sensitivities]
[--integrator one-step|exact] [--top N]``.

cProfile over a few rollouts at the solved lambda(t0), sorted by own time: where a step's
microseconds go (Python overhead, small numpy calls, Pinocchio and coal).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numpy as np

import redundancy
from redundancy.schemes import make_scheme
from redundancy.solver.rollout import rollout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", nargs="?", default="panda_line_sphere")
    parser.add_argument("--sensitivities", action="store_true")
    parser.add_argument("--integrator", choices=["one-step", "exact"])
    parser.add_argument("--rollouts", type=int, default=5)
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args()
    problem = redundancy.load(args.scene)
    scheme = make_scheme(problem)
    lambda0 = np.asarray(scheme.solve(problem).shooting.lambda0)
    dynamics = scheme.dynamics(problem)
    options = {
        "integrator": args.integrator or problem.settings.integrator,
        "substeps": scheme.settings.steps_per_segment,
        "costate0": lambda0,
        "sensitivities": args.sensitivities,
    }
    rollout(problem, dynamics, **options)  # warm-up
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(args.rollouts):
        rollout(problem, dynamics, **options)
    profile.disable()
    pstats.Stats(profile).sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main()
