"""``redundancy bench``: timings of the hot path on the built-in scenes, and pink on the same
Panda scene (figures in BENCHMARKS.md); ``redundancy compare``: every scheme on one scene
(:mod:`redundancy.bench.compare`)."""
