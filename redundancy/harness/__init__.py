"""The benchmark harness: problem sets generated feasible by construction, schemes swept over
them (locally or on Ray), the scoreboard, and the hot-path benchmark with its peer pink.

Its commands are ``redundancy problems generate``, ``sweep``, ``scoreboard`` and ``bench``
(their command-line parsing: :mod:`redundancy.cli.harness`).

Generation
    :mod:`~redundancy.harness.generate`: the one-sphere problems and the generator they share;
    :mod:`~redundancy.harness.clutter`: 3-8 obstacles of mixed shapes (``--scene clutter``);
    :mod:`~redundancy.harness.sets`: a set written into a folder with its ``index.json``;
    :mod:`~redundancy.harness.robots`: the robots known and the rules every problem meets;
    :mod:`~redundancy.harness.witness`: link capsules and the witness motion;
    :mod:`~redundancy.harness.scene_text`: a problem's YAML text, byte for byte.
Sweeps
    :mod:`~redundancy.harness.sweep`: every (problem, scheme) job as one ``redundancy run``;
    :mod:`~redundancy.harness.engines`: where the jobs run (local threads or Ray tasks);
    :mod:`~redundancy.harness.table`: ``results.csv`` and the per-scheme summary;
    :mod:`~redundancy.harness.scoreboard`: success rate against median solve time, per set.
The hot path
    :mod:`~redundancy.harness.scenes`: ``redundancy bench`` on the built-in scenes;
    :mod:`~redundancy.harness.pink`: pink's differential IK on the same Panda scene;
    :mod:`~redundancy.harness.row`: one measured figure;
    :mod:`~redundancy.harness.cppflow`: CppFlow's success criteria on its Panda problems.
"""
